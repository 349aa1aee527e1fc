"""What a user sees is what happened (issue 25): far targets refused, peak rows in the trajectory,
placeholders and events that cannot fire named, data read loudly, --set errors that point at the
item, progress on a pipe, Ctrl-C that says how to resume, no leftover chunks, a Result that reads.

Expected values come from the inputs (the typed target's geodesic distance is checked against a
spherical great-circle bound, the data files' counts are those written), never from the code's output.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest
from conftest import ROOT, reference_drop, run_cli, write_yaml

SMALL = ROOT / "tests" / "data" / "mc_small.yaml"


# ------------------------------------------------------------------ 1. far targets
def test_plan_refuses_a_target_beyond_reach(tmp_path):
    """Latitude and longitude swapped (1.44 N, 43.6 E for a release at 43.6 N, 1.44 E): thousands of km, exit 2."""
    geo = ["--set", "release.latitude_deg=43.6", "--set", "release.longitude_deg=1.44"]
    r = run_cli("plan", SMALL, "--target", "1.44,43.6", "--radius", "200", "-n", "20", "--out", tmp_path / "p", *geo)
    assert r.returncode == 2, r.stderr
    assert "--target 1.44,43.6" in r.stderr and "km from the scenario's release position" in r.stderr
    km = float(r.stderr.split("the target is ")[1].split(" km")[0].replace(",", ""))
    # great circle on spheres of the WGS-84 polar and equatorial radii bracket the geodesic distance
    p1, p2 = np.radians([43.6, 1.44]), np.radians([1.44, 43.6])
    c = math.acos(math.sin(p1[0]) * math.sin(p2[0]) + math.cos(p1[0]) * math.cos(p2[0]) * math.cos(p2[1] - p1[1]))
    assert 6356.752 * c <= km <= 6378.137 * c
    assert not (tmp_path / "p" / "plan.json").exists()
    r2 = run_cli("plan", SMALL, "--target-ne", "200000,0", "--radius", "200", "-n", "20", "--out", tmp_path / "q")
    assert r2.returncode == 2 and "--target-ne 200000,0" in r2.stderr and "200.0 km" in r2.stderr


def test_plan_target_round_trips_and_is_reported_as_typed(tmp_path):
    from airdrop.plan.job import PlanOptions, run_plan

    opts = PlanOptions(out=tmp_path / "p", scenario=SMALL, target_latlon=(43.61, 1.45), radius_m=300.0, n=30,
                       overrides=["release.latitude_deg=43.6", "release.longitude_deg=1.44"])
    res = run_plan(opts)
    assert res["target"]["latitude_deg"] == pytest.approx(43.61, abs=1e-7)
    assert res["target"]["longitude_deg"] == pytest.approx(1.45, abs=1e-7)


# ------------------------------------------------------------------ 2. rows at events and peaks
def test_trajectory_holds_the_summary_peaks(tmp_path):
    """The paper flight: the table's largest pull and qbar are the summary's, in rows marked as such."""
    import airdrop

    res = airdrop.simulate()
    df, s = res.trajectory, res.summary
    assert df["force_n"].max() == pytest.approx(s["peak_force_n"], rel=1e-6)
    assert df["qbar_pa"].max() == pytest.approx(s["max_qbar_pa"], rel=1e-6)
    marks = df["mark"].str.split(";").explode()
    assert {"peak_force", "max_qbar", "landing"} <= set(marks)
    for e in s["events"]:
        rows = df[df["mark"].str.contains(f"stage_peak:{e['name']}", regex=False)]
        assert len(rows) == 1 and rows["force_n"].iloc[0] == pytest.approx(e["peak_force_n"], rel=1e-6)
        assert (df["mark"].str.contains(f"event:{e['name']}", regex=False)).any()
    assert df["time_s"].is_monotonic_increasing


# ------------------------------------------------------------------ 3. placeholders
def test_placeholders_are_warned_written_and_refused_by_strict(tmp_path):
    scen = write_yaml(tmp_path / "s.yaml", {**reference_drop(), "placeholders": ["parachutes.main.cd", "vehicle.mass_kg"]})
    r = run_cli("simulate", scen, "--out", tmp_path / "o", "--set", "vehicle.mass_kg=100")
    assert r.returncode == 0, r.stderr
    assert "placeholder" in r.stderr and "parachutes.main.cd" in r.stderr and "vehicle.mass_kg" not in r.stderr
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["placeholders"] == ["parachutes.main.cd"]
    v = run_cli("validate", scen, "--strict")
    assert v.returncode == 2
    assert "refused by --strict" in v.stdout and "valid (" not in v.stdout
    assert "parachutes.main.cd" in v.stderr and "vehicle.mass_kg" in v.stderr


# ------------------------------------------------------------------ 4. events that cannot happen
def test_an_altitude_trigger_above_the_release_is_refused(tmp_path):
    scen = write_yaml(tmp_path / "s.yaml", reference_drop(**{"sequence": [
        {"name": "open", "when": {"altitude_m": 5000}, "deploy": ["main"]}]}))
    v = run_cli("validate", scen)
    assert v.returncode == 2
    assert "sequence.open.when.altitude_m" in v.stderr and "fires at release" in v.stderr
    s = run_cli("simulate", scen, "--out", tmp_path / "o")
    assert "fires at release" in s.stderr  # flown, but not in silence


def test_an_event_that_never_fires_is_named(tmp_path):
    seq = [{"name": "open", "when": {"time_s": 0}, "deploy": ["main"]},
           {"name": "cut", "when": {"dynamic_pressure_pa": 1.0e6}, "release": ["main"]}]
    scen = write_yaml(tmp_path / "s.yaml", reference_drop(sequence=seq))
    v = run_cli("validate", scen, "--json")
    assert v.returncode == 0 and json.loads(v.stdout)["events_never_fired"] == ["cut"]
    assert "cut (dynamic_pressure_pa 1e+06)" in v.stderr
    assert run_cli("validate", scen, "--strict").returncode == 2
    s = run_cli("simulate", scen, "--out", tmp_path / "o")
    assert s.returncode == 0 and "never fired: cut" in s.stderr
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["events_never_fired"] == ["cut"]


# ------------------------------------------------------------------ 5. data read
def test_measured_data_missing_values_are_counted(tmp_path):
    from airdrop.importers.measured import read_measured

    t = np.arange(40) * 0.5
    v = -5.0 - 0.1 * t
    v[[3, 4, 10]] = np.nan
    pd.DataFrame({"time_s": t, "v_up_mps": v, "altitude_m": 1000 + 5 * t}).to_csv(tmp_path / "d.csv", index=False)
    notes = read_measured(tmp_path / "d.csv").attrs["notes"]
    assert notes == ["v_up_mps: 3 of 40 rows missing (NaN or empty): not fitted there"]


def test_measured_data_in_the_wrong_order_is_refused_with_the_row(tmp_path):
    from airdrop.errors import InputError
    from airdrop.importers.measured import read_measured

    (tmp_path / "d.csv").write_text("time_s,v_up_mps\n0.0,-5\n0.5,-5.1\n0.4,-5.2\n1.0,-5.3\n")
    with pytest.raises(InputError, match=r"goes back at data row 3 \(0.4 after 0.5 in row 2\)"):
        read_measured(tmp_path / "d.csv")


def test_a_semicolon_csv_with_decimal_commas_is_read(tmp_path):
    from airdrop.importers.measured import read_measured

    (tmp_path / "d.csv").write_text("# exported by a spreadsheet\ntime_s;v_up_mps;altitude_m\n0,5;-5,25;1000\n1,0;-5,5;997,5\n")
    df = read_measured(tmp_path / "d.csv")
    assert df["time_s"].tolist() == [0.5, 1.0] and df["v_up_mps"].tolist() == [-5.25, -5.5]
    assert df["altitude_m"].tolist() == [1000.0, 997.5]


# ------------------------------------------------------------------ 6. --set errors
@pytest.mark.parametrize("item, needles", [
    ("dispersions.parachutes.main.cd={gauss: {sigma_pct: 8}}", ["dispersions.parachutes.main.cd", "unknown distribution 'gauss'"]),
    ("dispersions.parachutes.main.cd={normal: {sigma_pct: 8}", ["--set dispersions.parachutes.main.cd=", "not valid YAML"]),
])
def test_set_errors_point_at_the_item(item, needles):
    r = run_cli("validate", SMALL, "--set", item)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    for n in needles:
        assert n in r.stderr, r.stderr
    assert "unknown distribution 'main'" not in r.stderr


# ------------------------------------------------------------------ 8, 9. progress, Ctrl-C, leftovers
def test_montecarlo_progress_on_a_pipe_and_no_leftover_chunks(tmp_path):
    r = run_cli("montecarlo", SMALL, "-n", "40", "--chunk-size", "4", "--out", tmp_path / "mc", "-v")
    assert r.returncode == 0, r.stderr
    lines = [x for x in r.stderr.splitlines() if x.startswith("montecarlo: ")]
    assert len(lines) == 10 and lines[-1].startswith("montecarlo: 40/40 samples (100 %)")
    assert not (tmp_path / "mc" / "chunks").exists() and (tmp_path / "mc" / "samples.parquet").is_file()
    assert run_cli("montecarlo", SMALL, "-n", "40", "--out", tmp_path / "mc", "--resume").returncode == 2
    quiet = run_cli("montecarlo", SMALL, "-n", "8", "--out", tmp_path / "q", "--keep-chunks")
    assert quiet.returncode == 0 and "montecarlo: " not in quiet.stderr  # no -v, no terminal: silent
    assert len(list((tmp_path / "q" / "chunks").glob("chunk_*.parquet"))) > 0


def test_ctrl_c_says_what_was_kept_and_how_to_resume(tmp_path):
    out = tmp_path / "mc"
    # one job: chunks are flown and written one after another, so the first is on disk long before the
    # last (with a worker pool on a loaded machine the results can arrive in a burst at the end, and the
    # interrupt then came after the run had finished)
    args = [sys.executable, "-m", "airdrop", "montecarlo", str(SMALL), "-n", "3000", "--chunk-size", "20", "--jobs", "1",
            "--out", str(out), "-v"]
    env = {k: v for k, v in os.environ.items() if k != "AIRDROP_DEBUG"}
    # the child takes Ctrl-C as a terminal would deliver it: a suite started in the background by a
    # non-interactive shell inherits SIGINT ignored (POSIX), and Python then installs no KeyboardInterrupt
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 300
    while not list((out / "chunks").glob("chunk_*.parquet")) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "samples are kept in finished chunk files" in err and "resume with: airdrop montecarlo" in err
    resume = err.split("resume with: airdrop ")[1].splitlines()[0].split()
    assert resume[-1] == "--resume"
    r = run_cli(*resume, cwd=tmp_path, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "resumed:" in r.stdout and "chunks reused" in r.stdout
    reused = int(r.stdout.split("resumed: ")[1].split(" of")[0])
    assert reused > 0


# ------------------------------------------------------------------ 11, 12. Result and plots
def test_result_reads_as_a_summary_and_gives_its_figures():
    import airdrop

    res = airdrop.simulate()
    text = repr(res)
    assert "landing" in text and "peak loads" in text and "kN" in text and "test_eject" in text
    html = res._repr_html_()
    assert html.startswith("<table>") and "peak loads" in html
    figs = res.plots()
    assert {"trajectory_3d.png", "force.png", "height.png"} <= set(figs)
    ax3 = figs["trajectory_3d.png"].axes[0]
    spans = [np.ptp(ax3.get_xlim()), np.ptp(ax3.get_ylim()), np.ptp(ax3.get_zlim())]
    assert spans == pytest.approx([spans[0]] * 3)  # equal scales
    force = figs["force.png"].axes
    assert len(force) == 2 and force[1].get_xlim()[1] < 0.5 * force[0].get_xlim()[1]  # a zoom on the staged phase
    assert "test_eject" in [t.get_text() for t in force[0].texts]  # event lines labelled


def test_values_are_rounded_to_what_their_interval_supports():
    from airdrop.output.units import quantity, round_to_interval

    assert round_to_interval(0.8200828542017906, 0.012) == 0.820
    assert round_to_interval(1234.5678, 37.0) == 1235.0
    assert round_to_interval(0.8200828542017906, None) == 0.820083
    assert quantity(157599.77, "N") == "157.6 kN" and quantity(404.12, "N") == "404.1 N"
