"""The ``simulate`` job: one staged flight of a scenario, written as trajectory.parquet and summary.json."""

from __future__ import annotations

from pathlib import Path

from .output.io import prepare_out_dir, write_json, write_parquet
from .scenario import load_scenario
from .scenario.compile import (
    Flight,
    compile_scenario,
    flight_summary,
    run_one,
    trajectory_table,
)
from .scenario.provenance import run_metadata

PRODUCTS = ["trajectory.parquet", "summary.json"]


def simulate(scenario_path: str | Path | None, out: str | Path, overrides: list[str] | None = None,
             overwrite: bool = False, plots: bool = False) -> tuple[dict, Flight]:
    """Run one flight and write its outputs atomically into ``out``.

    Returns the summary dict and the flight. Inputs are validated (and the output folder checked)
    before anything runs, so bad input never leaves partial results.
    """
    scen, base, _ = load_scenario(scenario_path, overrides)
    comp = compile_scenario(scen, base)
    out = prepare_out_dir(out, PRODUCTS, overwrite)
    flight = run_one(comp)
    summary = flight_summary(comp, flight)
    df = trajectory_table(comp, flight)
    write_parquet(out / "trajectory.parquet", df, metadata=run_metadata(comp))
    if plots:
        from .output.plots import trajectory_plots

        summary["plots"] = [str(p.name) for p in trajectory_plots(df, summary, out)]
    summary["outputs"] = {"trajectory": "trajectory.parquet", "summary": "summary.json"}
    write_json(out / "summary.json", summary)
    return summary, flight
