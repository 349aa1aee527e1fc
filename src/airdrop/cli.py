"""The ``airdrop`` command line. It only parses arguments and prints; the work lives in the job modules.

Exit codes: 0 ok, 2 bad input (message names the field, file or line), 1 internal error or a run
that could not complete.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import List, Optional

import typer

HELP = """Parachute airdrop analysis: staged 6-DOF flight, landing dispersion, identification, diagnosis.

Every command takes a YAML scenario (default: the packaged paper airdrop, Cao & Wei 2020) and
--set PATH=VALUE overrides, e.g. --set parachutes.main.cd=0.7 --set release.altitude_m=3000.
Outputs are JSON and Parquet; exit codes: 0 ok, 2 bad input, 1 internal error.

  airdrop simulate --out results/one          one flight: trajectory.parquet, summary.json
  airdrop montecarlo -n 1000 --out results/mc landing dispersion: samples.parquet, summary.json
  airdrop identify --data drop.csv --param parachutes.test.cd=0.5:1.0 --channel v_up_mps --out results/id
  airdrop diagnose --data drop.csv --out results/diag
  airdrop import avaps D2024.2 --out results/sonde
"""

app = typer.Typer(help=HELP, add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                  context_settings={"help_option_names": ["-h", "--help"]})

ScenarioArg = typer.Argument(None, help="Scenario YAML file (default: the packaged paper_airdrop.yaml).",
                             show_default=False)
SetOpt = typer.Option(None, "--set", help="Override a scenario value: PATH=VALUE (repeatable), list items by name, "
                      "e.g. parachutes.main.cd=0.7 or sequence.test_eject.when.dynamic_pressure_pa=800.")
OutOpt = typer.Option(..., "--out", help="Output folder (must not already hold results unless --overwrite).")
OverwriteOpt = typer.Option(False, "--overwrite", help="Replace results already in --out.")
PlotsOpt = typer.Option(False, "--plots", help="Also write PNG figures.")


def _echo_json(obj) -> None:
    from .output.io import _clean_nan, _json_default

    typer.echo(json.dumps(_clean_nan(json.loads(json.dumps(obj, default=_json_default))), indent=2))


@app.command()
def simulate(
    scenario: Optional[Path] = ScenarioArg,
    out: Path = OutOpt,
    set_: Optional[List[str]] = SetOpt,
    overwrite: bool = OverwriteOpt,
    plots: bool = PlotsOpt,
) -> None:
    """Fly one staged airdrop from release to landing.

    Writes trajectory.parquet (time_s, north_m, east_m, altitude_m, velocities, airspeed, Mach,
    qbar, angle of attack, Euler angles, mass, canopy pull force_n, stage) and summary.json
    (landing, events, max_qbar_pa, peak_force_n); --plots adds the paper's Figures 3-8 as PNG.
    """
    from .simulate import simulate as run

    summary, flight = run(scenario, out, set_, overwrite, plots)
    land = summary["landing"]
    if land is None:
        typer.echo(f"flight did not complete: {summary['reason']}; partial results in {out}", err=True)
        raise typer.Exit(1)
    typer.echo(f"landed after {land['time_s']:.2f} s at north {land['north_m']:.1f} m, east {land['east_m']:.1f} m, "
               f"{land['speed_mps']:.2f} m/s; peak pull {summary['peak_force_n']:.4g} N, max qbar {summary['max_qbar_pa']:.4g} Pa")
    typer.echo(f"results in {out}/ (trajectory.parquet, summary.json{', *.png' if plots else ''})")


@app.command()
def validate(scenario: Optional[Path] = ScenarioArg, set_: Optional[List[str]] = SetOpt) -> None:
    """Check a scenario (keys, types, ranges, parachute and event references, table files) without running it."""
    from .scenario import load_scenario
    from .scenario.compile import compile_scenario

    scen, base, _ = load_scenario(scenario, set_)
    comp = compile_scenario(scen, base)
    if scen.dispersions:
        from .montecarlo.dispersion import parse_dispersions

        parse_dispersions(scen, comp)
    typer.echo(f"{scenario or 'default scenario'}: valid ({len(scen.parachutes)} parachutes, {len(scen.sequence)} events, "
               f"{len(comp.index)} numeric parameters)")


@app.command()
def schema(out: Optional[Path] = typer.Option(None, "--out", help="Write the JSON Schema here instead of printing it.")) -> None:
    """Print the JSON Schema of the scenario format."""
    from .output.io import write_json
    from .scenario import Scenario

    sch = Scenario.model_json_schema()
    if out is None:
        typer.echo(json.dumps(sch, indent=2))
    else:
        write_json(out, sch)


@app.command()
def params(scenario: Optional[Path] = ScenarioArg, set_: Optional[List[str]] = SetOpt) -> None:
    """List the dotted parameter paths of a scenario with their values (usable in --set, dispersions, --param)."""
    from .scenario import load_scenario
    from .scenario.compile import compile_scenario

    scen, base, _ = load_scenario(scenario, set_)
    comp = compile_scenario(scen, base)
    for path, slot in comp.index.items():
        typer.echo(f"{path} = {comp.p[slot]:g}")


@app.command("import")
def import_(
    kind: str = typer.Argument(..., help="avaps | altus-metrum | cats | eoss | wyoming | era5"),
    file: Path = typer.Argument(..., help="The source file (CATS: the flight CSV; give the GNSS CSV with --gnss)."),
    out: Path = OutOpt,
    gnss: Optional[Path] = typer.Option(None, "--gnss", help="CATS GNSS CSV."),
    latitude: Optional[float] = typer.Option(None, "--latitude", help="ERA5: latitude, deg."),
    longitude: Optional[float] = typer.Option(None, "--longitude", help="ERA5: longitude, deg."),
    time: Optional[str] = typer.Option(None, "--time", help="ERA5: ISO time, e.g. 2023-10-13T12:00."),
    overwrite: bool = OverwriteOpt,
) -> None:
    """Read a flight log, dropsonde or weather file into measured.parquet, atmosphere.csv, wind.csv and scenario.yaml."""
    from .errors import InputError
    from .importers import KINDS, run_import

    if kind not in KINDS:
        raise InputError(f"import: unknown kind '{kind}' (allowed: {', '.join(KINDS)})")
    summary = run_import(kind, file, out, gnss=gnss, latitude_deg=latitude, longitude_deg=longitude, time=time,
                         overwrite=overwrite)
    _echo_json(summary)


@app.command()
def montecarlo(
    scenario: Optional[Path] = ScenarioArg,
    n: int = typer.Option(1000, "-n", "--samples", help="Number of samples."),
    seed: int = typer.Option(0, "--seed", help="Run seed; sample i depends on (seed, i) only."),
    jobs: int = typer.Option(1, "--jobs", "-j", help="Local workers (-1: all cores)."),
    out: Path = OutOpt,
    backend: str = typer.Option("loky", "--backend", help="loky (local processes) or dask (distributed; airdrop[dask])."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Dask scheduler address, e.g. tcp://host:8786 "
                                            "(default with --backend dask: a local cluster of --jobs workers)."),
    resume: bool = typer.Option(False, "--resume", help="Complete an interrupted run in --out, keeping its finished chunks."),
    plots: bool = PlotsOpt,
    set_: Optional[List[str]] = SetOpt,
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar (also off when stderr is not a terminal)."),
    chunk_size: Optional[int] = typer.Option(None, "--chunk-size", help="Samples per chunk (one compiled call, one chunk file)."),
    overwrite: bool = OverwriteOpt,
    ejection_event: Optional[str] = typer.Option(None, "--ejection-event", help="Event whose angle of attack is summarised "
                                                 "(default: the one deploying parachute 'test', else the first pitot trigger)."),
) -> None:
    """Landing dispersion under the scenario's dispersions: (Cao & Wei 2020, section 3).

    Writes samples.parquet (a row per sample: dispersed inputs, landing point, miss distance, state at
    each event), summary.json (CEP estimates, per-axis statistics and normality, ellipses, angle of
    attack at ejection, sensitivity), report.md (our figures beside the paper's) and, with --plots,
    Figures 9-14 as PNG. Finished chunks are kept in --out/chunks; --resume completes a killed run.
    """
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):  # the statistics' small lstsq
        os.environ.setdefault(var, "1")  # calls run ~20x slower with BLAS threads beside the workers
    os.environ.setdefault("ARROW_DEFAULT_MEMORY_POOL", "system")  # freed table memory goes back to the OS
    from .errors import SimulationError
    from .montecarlo.runner import run_montecarlo

    try:
        s = run_montecarlo(scenario, out, n, seed, jobs, backend, scheduler, resume, plots, set_, quiet, chunk_size,
                           overwrite, ejection_event)
    except SimulationError as exc:
        typer.echo(f"error: {exc}", err=True)
        sys.exit(1)  # not typer.Exit: main() runs click with standalone_mode=False, which returns its code
    if s["n_failed"] == s["n"]:
        typer.echo(f"error: every sample failed ({s['failures']}); results in {out}", err=True)
        sys.exit(1)
    md = s["miss_distance"]
    cep = f"{s['cep_m']:.1f} m" if s["cep_m"] is not None else "n/a"
    mean = f"{md['mean_m']:.1f} m" if md["mean_m"] is not None else "n/a"
    typer.echo(f"{s['n']} samples ({s['n_failed']} failed) in {s['_run']['wall_s']:.1f} s: CEP {cep}, mean miss distance "
               f"{mean}; results in {out}/ (samples.parquet, summary.json, report.md{', *.png' if plots else ''})")


@app.command()
def diagnose(
    scenario: Optional[Path] = ScenarioArg,
    data: List[Path] = typer.Option(..., "--data", help="Measured data: CSV or Parquet with time_s and trajectory "
                                    "channels (repeatable: several flights, diagnosed together)."),
    scenarios: Optional[List[Path]] = typer.Option(None, "--scenario", help="Scenario of a flight (repeatable: one for "
                                                   "all flights or one per --data, in order; instead of SCENARIO)."),
    channel: Optional[List[str]] = typer.Option(None, "--channel", help="Channel to compare (repeatable; default: all in the data)."),
    set_: Optional[List[str]] = SetOpt,
    seed: int = typer.Option(0, "--seed", help="Seed for the multi-start fits."),
    out: Path = OutOpt,
    sigma: Optional[List[str]] = typer.Option(None, "--sigma", help="Known noise of a channel: CHANNEL=VALUE (default: estimated)."),
    plots: bool = PlotsOpt,
    overwrite: bool = OverwriteOpt,
    quiet: bool = typer.Option(False, "--quiet", help="No progress messages."),
    verbose: bool = typer.Option(False, "-v", "--verbose", help="Progress on stderr (one line per round) also "
                                 "without a terminal."),
) -> None:
    """Find what the model gets wrong against measured data, name the cause, extend the model and measure the gain.

    Tries wind, atmosphere, drag_coefficient, drag_law, apparent_mass, inflation, mass, height_reference,
    sensor_lag and sensor_bias, each fitted and scored on held-out data and by a Bayes factor with priors
    (the scenario's dispersions: or documented defaults); effects the channels cannot identify are
    refused. With several --data the hardware effects are shared across the flights. Writes
    diagnosis.json, report.md and scenario_extended.yaml (one per flight when several).
    """
    from .diagnose.diagnosis import run_diagnose
    from .errors import InputError

    if scenario is not None and scenarios:
        raise InputError("diagnose: give the scenario either as SCENARIO or with --scenario, not both")
    scen = list(scenarios) if scenarios else scenario
    show = (lambda msg: typer.echo(msg, err=True)) if (not quiet and (verbose or sys.stderr.isatty())) else None
    res = run_diagnose(scen, list(data), channel, set_, seed, out, plots, overwrite, sigma, progress=show)
    typer.echo(f"cause: {res['cause']}; effects: {', '.join(e['effect'] for e in res['effects']) or 'none'}; "
               f"RMSE ratio {res['gain']['rmse_ratio']:.3g} (held-out {res['gain']['holdout_rmse_ratio']:.3g})")
    typer.echo(f"results in {out}/ (diagnosis.json, report.md, scenario_extended.yaml)")


@app.command()
def identify(
    scenario: Optional[Path] = ScenarioArg,
    data: Optional[Path] = typer.Option(None, "--data", help="Measured data: CSV or Parquet with time_s (s from release) "
                                        "and trajectory channels (default: the identification section's data)."),
    param: Optional[List[str]] = typer.Option(None, "--param", help="Parameter to identify and its search box: "
                                              "PATH=LO:HI (repeatable), e.g. parachutes.test.cd=0.5:1.0."),
    channel: Optional[List[str]] = typer.Option(None, "--channel", help="Measured channel to fit (repeatable), e.g. "
                                                "v_up_mps or force_n."),
    window: Optional[str] = typer.Option(None, "--window", help="Fit window START:END, s from release (default: all data)."),
    set_: Optional[List[str]] = SetOpt,
    seed: Optional[int] = typer.Option(None, "--seed", help="GA seed (stage i uses seed + i; default 0)."),
    out: Path = OutOpt,
    plots: bool = PlotsOpt,
    population: Optional[int] = typer.Option(None, "--population", help="GA population (paper: 100)."),
    generations: Optional[int] = typer.Option(None, "--generations", help="GA generations (paper: 100)."),
    crossover: Optional[float] = typer.Option(None, "--crossover", help="GA crossover probability (paper: 0.7)."),
    mutation: Optional[float] = typer.Option(None, "--mutation", help="GA mutation probability per bit (paper: 0.001)."),
    sigma: Optional[List[str]] = typer.Option(None, "--sigma", help="Known noise of a channel: CHANNEL=VALUE in its units "
                                              "(default: estimated from the residuals)."),
    jobs: Optional[int] = typer.Option(None, "--jobs", "-j", help="Worker processes for the simulations (default: up to 2)."),
    overwrite: bool = OverwriteOpt,
) -> None:
    """Identify scenario parameters from measured data: genetic algorithm, then least squares (Cao & Wei 2020, 4.2).

    One stage from --param/--channel/--window, or the stages of the scenario's identification:
    section in order (each later stage flies with the earlier stages' values). Writes identified.json
    (values, 95 % intervals, std, correlations, rmse per channel, evaluations, windows) and fit.parquet
    (time_s; per channel measured, simulated, residual); --plots adds fit and residual figures.
    """
    from .identify.problem import run_identify

    ga = {"population": population, "generations": generations, "crossover": crossover, "mutation": mutation}
    show = (lambda msg: typer.echo(msg, err=True)) if sys.stderr.isatty() else None
    res = run_identify(scenario, data, param, channel, window, set_, seed, out, plots, ga, sigma, overwrite,
                       n_jobs=jobs, progress=show)
    for name, v in res["parameters"].items():
        typer.echo(f"{name} = {v['value']:.6g} (95% {v['ci95'][0]:.6g} .. {v['ci95'][1]:.6g})")
    rmse = ", ".join(f"{c} {v:.4g}" for c, v in res["rmse"].items() if v is not None)
    typer.echo(f"rmse: {rmse}; {res['evaluations']} flights in {res['elapsed_s']:.1f} s; results in {out}/ "
               f"(identified.json, fit.parquet{', *.png' if plots else ''})")


def main() -> None:
    """Console entry point with the exit-code contract."""
    from .errors import InputError

    try:
        # without standalone mode click returns (not raises) the code of a typer.Exit
        rc = app(standalone_mode=False)
    except InputError as exc:
        typer.echo(f"error: {exc}", err=True)
        sys.exit(2)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except typer.Abort:
        typer.echo("aborted", err=True)
        sys.exit(1)
    except Exception as exc:
        # click's usage errors (a bad option, command or value) carry their own exit code (2) and
        # message; matched by shape because typer may bring its own copy of click
        if callable(getattr(exc, "show", None)) and isinstance(getattr(exc, "exit_code", None), int):
            exc.show()
            sys.exit(exc.exit_code)
        if os.environ.get("AIRDROP_DEBUG"):
            raise
        typer.echo(f"internal error: {exc.__class__.__name__}: {exc} (set AIRDROP_DEBUG=1 for a traceback)", err=True)
        sys.exit(1)
    sys.exit(rc if isinstance(rc, int) else 0)


if __name__ == "__main__":
    main()
