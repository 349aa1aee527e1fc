"""Print the README's validation table (markdown): three real descents against the simulator.

Run from the repository root:  .venv/bin/python benchmarks/validation_table.py [--json FILE]

Reads validation/data (the real records; see its README for sources and licences). The numbers
are computed by tests/validation/validation_flights.py, the same code the validation tests
(tests/validation, run by `make test`) assert on; its module docstring states every treatment
(start of the dropsonde comparison, barometric-to-geometric heights, ERA5 time, GPS-drift wind).
Columns: "team" = the imported scenario with the teams' Cd*S (the dropsonde's: ASPEN's
0.61 x 900 cm2); "identified" = Cd*S identified from the record (rockets: per stage, plus the
main's opening delay and fill time). Errors are simulated minus measured, in % of the measured
value; landing misses are distances between the simulated and the measured landing point, in %
of the measured drift.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests" / "validation"))

import validation_flights as V  # noqa: E402


def _jsonable(obj):
    import numpy as np
    import pandas as pd

    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items() if not isinstance(v, pd.DataFrame)}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, (np.floating, np.integer)):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, help="also write every number to this JSON file")
    args = ap.parse_args(argv)
    if not V.data_available():
        print(f"real data not found in {V.DATA} (needs {', '.join(f.name for f in V.FILES)})", file=sys.stderr)
        return 2
    results, timing = [], {}
    with tempfile.TemporaryDirectory(prefix="airdrop-validation-") as tmp:
        for name in ("dropsonde", "genesis", "prometheus"):
            t0 = time.perf_counter()
            results.append(getattr(V, name)(Path(tmp)))
            timing[name] = time.perf_counter() - t0
    sonde, gen, pro = results

    print("## Validation against real descents\n")
    print(V.markdown_table(results))
    print("\n### Main parachute opening\n")
    print(V.transient_table([gen, pro]))
    print("\n### Notes\n")
    vs = [b["v_sqrt_rho"] for b in sonde["bands"]]
    print(f"- Dropsonde: compared from t0 = {sonde['t0_s']:.2f} s (end of the equilibration: canopy open, GPS no "
          f"longer extrapolating the aircraft) from the measured state, with its own atmosphere and wind. "
          f"Identified Cd*S {sonde['identified']['cds']:.4f} m2 (cd {sonde['identified']['cd']:.3f}, 95 % "
          f"{sonde['identified']['cd_ci95'][0]:.3f}-{sonde['identified']['cd_ci95'][1]:.3f}); the record's "
          f"v*sqrt(rho) runs {max(vs):.2f} (top band) to {vs[-1]:.2f} (bottom band), which a constant Cd cannot follow. "
          f"The GPS Doppler vertical speed integrates to {100 * sonde['doppler_to_altitude_ratio']:.1f} % of the "
          f"altitude drop, so descent rates are taken from the altitude track.")
    for res in (gen, pro):
        tr = res["transient"]
        name = res["flight"].split(",")[0]
        apo = res["z_apogee_m"] - res["summary"]["ground_altitude_m"]
        print(f"- {name}: heights converted from barometric to geometric ({apo:.0f} m apogee vs the log's "
              f"{res['summary']['apogee_agl_m']:.0f} m); main trigger at {res['z_deploy']:.0f} m MSL. "
              f"Fall time with identified Cd*S but instant opening: {res['fall']['identified_instant']:.1f} s "
              f"({V.pct(res['fall']['identified_instant'], res['fall']['measured']):+.1f} %). Opening delay "
              f"{tr['delay_s']:.2f} s, fill time {tr['fill_time_s']:.2f} s"
              + (" (delay and fill time not separately identifiable from this log: correlation "
                 f"{tr['correlation']['matrix'][0][1]:.3f})" if tr["unidentifiable"] else "") + ".")
    print(f"- Genesis: ERA5 at {V.GENESIS_UTC}; landing miss with the identified values at "
          + ", ".join(f"{k[11:16]} UTC {v:.0f} m" for k, v in gen["miss_by_hour_m"].items()) + ".")
    print(f"- Prometheus: US76 + {pro['temperature_offset_k']:g} K (the importer's estimate); wind from its own GPS "
          f"drift (the drift row is a consistency check); without wind the miss is {pro['no_wind_miss_m']:.0f} m. "
          f"Its accelerometer peaks at {pro['accelerometer']['peak_mps2']:.0f} m/s2 "
          f"{pro['accelerometer']['peak_after_event_s']:.2f} s after the main event (line stretch), beyond a "
          f"drag-area model.")
    print("- Runtime: " + ", ".join(f"{k} {v:.1f} s" for k, v in timing.items()) + ".")
    print("- Data: dropsonde from the BEACH dataset (ORCESTRA; Gloeckner et al., Earth Syst. Sci. Data 18, 4425, "
          "2026, doi:10.5194/essd-18-4425-2026); Genesis and Prometheus logs from the RocketPy project (MIT, "
          "Copyright (c) 2018 Giovani Hidalgo Ceotto; the teams permitted their use); contains modified Copernicus "
          "Climate Change Service information [2024] (ERA5, Hersbach et al., doi:10.24381/cds.bd0915c6).")
    if args.json:
        args.json.write_text(json.dumps(_jsonable({r["flight"]: r for r in results}), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
