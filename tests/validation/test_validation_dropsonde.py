"""Validation on the HALO dropsonde (RD41, 2024-08-11): fall time, descent rate by altitude band,
landing point and the identified drag area, with the sonde's own atmosphere and wind.

What is compared and why: see ``validation_flights`` (module docstring and ``dropsonde``). The
measured values are the record's (GPS altitude / position of the imported measured.parquet);
the facts they must match are from validation/data/README.md. Tolerances are error budgets of
physics and data quality, stated at each test; none is a margin around the current result.
"""

from __future__ import annotations

import pytest
import validation_flights as V


@pytest.fixture(scope="module")
def sonde(tmp_path_factory):
    return V.dropsonde(tmp_path_factory.mktemp("validation_dropsonde"))


def test_record_matches_the_documented_facts(sonde):
    # README: released at 13,866 m; last fix 11.6 m above the sea 998.5 s later, ~10.8 km away
    assert sonde["summary"]["release"]["altitude_m"] == pytest.approx(13866, abs=1)
    assert sonde["measured"]["fall_s"] == pytest.approx(998.5, abs=0.1)
    assert sonde["measured"]["last_altitude_m"] == pytest.approx(11.6, abs=0.1)
    assert sonde["measured"]["drift_m"] == pytest.approx(10800, rel=0.01)
    assert sonde["t0_s"] == pytest.approx(10.0, abs=0.1)  # the first frame after the equilibration


def test_identified_drag_area_is_determined_and_close_to_aspen_value(sonde):
    ident = sonde["identified"]
    lo, hi = ident["cd_ci95"]
    assert not ident["at_bound"]
    assert lo < ident["cd"] < hi
    # 988 s of descent at 2 Hz fix a single Cd*S tightly: a 95 % interval wider than +-5 % would
    # mean the fit (or the data channel) is broken
    assert (hi - lo) / 2 < 0.05 * ident["cd"]
    # ASPEN's fall model for this sonde type (Cd 0.61 on 900 cm2) is a fleet value; one sonde's
    # canopy and mass scatter around it by a few per cent: 10 % is the plausibility bound
    assert ident["cds"] == pytest.approx(V.TEAM_CDS["dropsonde"]["main"], rel=0.10)


def test_fall_time_within_two_percent_after_identification(sonde):
    # the criterion. Budget: a constant-Cd canopy leaves band residuals of up to ~3 %
    # (below: the record's v*sqrt(rho) drifts with altitude) whose fall-time integral is a
    # weighted mean of them, so the total is below the largest band error.
    err = V.pct(sonde["identified"]["fall_s"], sonde["measured"]["fall_s"])
    assert abs(err) < 2.0


def test_fall_time_with_the_teams_value(sonde):
    # without identification: the time error is about half the drag-area error (v ~ (Cd S)^-1/2);
    # a fleet value within 10 % of this sonde's gives <= 5 %
    assert abs(V.pct(sonde["team"]["fall_s"], sonde["measured"]["fall_s"])) < 5.0
    assert abs(V.pct(sonde["as_imported"]["fall_s"], sonde["measured"]["fall_s"])) < 5.0


def test_landing_miss_well_under_the_drift(sonde):
    # The wind table is the sonde's own GPS velocity, so the drift is reproduced up to the timing
    # of the fall through each wind layer (band-rate errors of ~3 % over 1000 s at ~10 m/s of
    # wind: ~300 m) plus the uncertain first seconds (GPS extrapolating the aircraft: ~100 m).
    # 5 % of the 10.8 km drift (540 m) covers that budget.
    drift = sonde["measured"]["drift_m"]
    for case in ("identified", "team", "as_imported"):
        assert sonde[case]["miss_m"] < 0.05 * drift, case


def test_descent_rate_by_altitude_band(sonde):
    # 2 km bands, rates from the altitude tracks. Budget 5 %: the model's constant Cd against a
    # record whose v*sqrt(rho) changes by ~5 % from 12 km to the sea (README: "stays near 10.7";
    # the canopy's Reynolds number falls ~40 % aloft), humidity (the table's density is dry:
    # ~1 % lighter moist air near the sea) and GPS altitude noise (< 0.2 % over 2 km).
    for b in sonde["bands"]:
        assert abs(V.pct(b["identified"], b["measured"])) < 5.0, b["band_m"]
        assert abs(V.pct(b["team"], b["measured"])) < 5.0, b["band_m"]
    # the record slows down with the density (19.7 m/s at 13 km, 10.1 m/s near the sea) at a
    # nearly constant v*sqrt(rho), the README's 10.7 (its spread is what a constant Cd can't follow)
    rates = [b["measured"] for b in sonde["bands"]]
    assert rates == sorted(rates, reverse=True)
    for b in sonde["bands"]:
        assert b["v_sqrt_rho"] == pytest.approx(10.7, rel=0.05), b["band_m"]
