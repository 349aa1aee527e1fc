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

from .cli_common import (
    BackendOpt,
    Centre,
    ExportFormat,
    ImportKind,
    Jobs,
    Json,
    Out,
    Overwrite,
    Plots,
    ProfileAt,
    Progress,
    Quiet,
    Sampler,
    ScenarioArg,
    Scheduler,
    Seed,
    Sets,
    Sigmas,
    Solver,
    Ui,
    Verbose,
    _load,
    outputs_line,
    progress_mode,
    single_threaded_blas,
    warn_flown,
    with_solver,
)

HELP = """Parachute airdrop analysis: staged 6-DOF flight, landing dispersion, identification, diagnosis.

Every command takes a YAML scenario (default: the packaged paper airdrop, Cao & Wei 2020) and
--set PATH=VALUE overrides, e.g. --set parachutes.main.cd=0.7 --set release.altitude_m=3000.
Outputs are JSON and Parquet; --json prints a command's summary as JSON; exit codes: 0 ok,
2 bad input, 1 internal error.

\b
Examples:
  airdrop simulate --out results/one             one flight: trajectory.parquet, summary.json
  airdrop montecarlo -n 1000 --out results/mc    landing dispersion: samples.parquet, summary.json
  airdrop import avaps D20240811_141701.2 --out sonde       a dropsonde: measured.parquet, scenario.yaml
  airdrop identify sonde/scenario.yaml --data sonde/measured.parquet --param parachutes.main.cd=0.3:1.2 \\
      --channel v_up_mps --out results/id
  airdrop diagnose sonde/scenario.yaml --data sonde/measured.parquet --out results/diag
  airdrop validate my.yaml --json                check a scenario, for CI
"""

app = typer.Typer(help=HELP, add_completion=True, no_args_is_help=True, rich_markup_mode=None,
                  context_settings={"help_option_names": ["-h", "--help"]})


def _version(value: bool) -> None:
    if value:
        from . import __version__

        typer.echo(f"airdrop {__version__}")
        raise typer.Exit()


@app.callback()
def _root(version: bool = typer.Option(False, "--version", help="Print the version and exit.", is_eager=True,
                                       callback=_version)) -> None:
    pass


@app.command()
def simulate(
    scenario: ScenarioArg = None,
    out: Out = ...,
    set_: Sets = None,
    overwrite: Overwrite = False,
    plots: Plots = False,
    solver: Solver = None,
    quiet: Quiet = False,
    verbose: Verbose = False,
    json_: Json = False,
) -> None:
    """Fly one staged airdrop from release to landing.

    Writes trajectory.parquet (time_s, north_m, east_m, altitude_m, velocities, airspeed, Mach,
    qbar, angle of attack, Euler angles, mass, canopy pull force_n, stage) and summary.json
    (landing, events, max_qbar_pa, peak_force_n); --plots adds the paper's Figures 3-8 as PNG.
    """
    from .output.units import quantity
    from .simulate import simulate as run

    ui = Ui(quiet, verbose, json_)
    summary, flight = run(scenario, out, with_solver(set_, solver), overwrite, plots)
    land = summary["landing"]
    for w in summary.get("warnings", []):
        typer.echo(f"warning: {w}", err=True)
    warn_flown(summary)
    if land is None:
        ui.result(summary)
        ui.fail(f"flight did not complete: {summary['reason']}; partial results in {out}")
    ui.result(summary, f"landed after {land['time_s']:.2f} s at north {land['north_m']:.1f} m, east {land['east_m']:.1f} m, "
              f"{land['speed_mps']:.2f} m/s; peak pull {quantity(summary['peak_force_n'], 'N')}, "
              f"max qbar {quantity(summary['max_qbar_pa'], 'Pa')}",
              outputs_line(out, ["trajectory.parquet", "summary.json"] + (["*.png"] if plots else [])))
    ui.detail(*(f"  {e['name']}: t {e['time_s']:.3f} s, altitude {e['altitude_m']:.1f} m, qbar {quantity(e['qbar_pa'], 'Pa')}, "
                f"peak pull {quantity(e.get('peak_force_n'), 'N')}"
                for e in summary.get("events", []) if e.get("time_s") is not None))


@app.command()
def validate(scenario: ScenarioArg = None, set_: Sets = None,
             strict: bool = typer.Option(False, "--strict", help="Exit 2 when the scenario lists placeholders (guessed "
                                         "values) or an event never fires in the nominal flight; the message says which."),
             quiet: Quiet = False, verbose: Verbose = False, json_: Json = False) -> None:
    """Check a scenario (keys, types, ranges, parachute and event references, table files, dispersions,
    events that cannot happen) and fly its nominal flight once to find events that never fire.

    An altitude trigger at or above the release altitude (it fires at t = 0: a height above ground
    where altitudes are above mean sea level?) or below the ground is refused, exit 2. Values listed
    under `placeholders:` (written by `airdrop import` where the source is silent), less those given
    with --set, and events that never fire in the nominal flight are named in a warning on stderr;
    exit 0, or 2 with --strict (which says what it refuses).
    """
    from .errors import InputError
    from .scenario.compile import events_list, run_one
    from .scenario.feasibility import event_problems, never_fired, trigger_text
    from .scenario.provenance import open_placeholders

    ui = Ui(quiet, verbose, json_)
    scen, _, comp = _load(scenario, set_)
    factors = 0
    if scen.dispersions:
        from .montecarlo.dispersion import parse_dispersions

        factors = len(parse_dispersions(scen, comp).factors)
    if scen.identification is not None:
        from .identify.options import stages_from_section
        from .scenario import located

        with located(scen):
            stages_from_section(scen.identification)
    problems = event_problems(scen)
    if problems:
        raise InputError("; ".join(p.message for p in problems))
    left = open_placeholders(scen, [s.split("=", 1)[0].strip() for s in set_ or []])
    nominal = run_one(comp, trajectory=False)
    silent = never_fired(events_list(comp, nominal.events))
    summary = {"scenario": str(scenario or "default scenario"), "name": scen.name, "valid": True,
               "parachutes": len(scen.parachutes), "events": len(scen.sequence), "parameters": len(comp.index),
               "dispersed": factors, "placeholders": left, "events_never_fired": silent,
               "nominal_flight": nominal.reason}
    refused = []
    if left:
        refused.append(f"{len(left)} placeholder value(s), not measured nor given: {', '.join(left)} (set them, e.g. "
                       "airdrop import ... --vehicle FILE or --set PATH=VALUE, and drop them from placeholders:)")
    if silent:
        refused.append(f"event(s) that never fire in the nominal flight ({nominal.reason}): "
                       + ", ".join(f"{n} ({trigger_text(scen, n)})" for n in silent))
    summary["refused"] = refused if strict else []
    head = f"{summary['scenario']}: valid"
    if strict and refused:
        summary["valid"] = False
        head = f"{summary['scenario']}: refused by --strict"
    ui.result(summary, f"{head} ({len(scen.parachutes)} parachutes, {len(scen.sequence)} events, "
              f"{len(comp.index)} numeric parameters{f', {factors} dispersed' if factors else ''})")
    for line in refused:
        typer.echo(f"{'error (--strict)' if strict else 'warning'}: {line}", err=True)
    if strict and refused:
        raise typer.Exit(2)


@app.command()
def schema(out: Optional[Path] = typer.Option(None, "--out", metavar="FILE", help="Write the JSON Schema here instead of printing it."),
           quiet: Quiet = False, verbose: Verbose = False) -> None:
    """Print the JSON Schema of the scenario format (the whole file, dispersions and identification included)."""
    from .output.io import write_json
    from .scenario import Scenario

    ui = Ui(quiet, verbose)
    sch = Scenario.model_json_schema()
    if out is None:
        typer.echo(json.dumps(sch, indent=2))
    else:
        write_json(out, sch)
        ui.detail(f"schema written to {out}")


@app.command()
def params(scenario: ScenarioArg = None, set_: Sets = None, quiet: Quiet = False,
           verbose: Verbose = False, json_: Json = False) -> None:
    """List the dotted parameter paths of a scenario with their values (usable in --set, dispersions, --param)."""
    ui = Ui(quiet, verbose, json_)
    _, _, comp = _load(scenario, set_)
    values = {path: float(comp.p[slot]) for path, slot in comp.index.items()}
    ui.result(values, *(f"{path} = {v:g}" for path, v in values.items()))


@app.command("import")
def import_(
    kind: ImportKind = typer.Argument(..., metavar="KIND", help="The source format: avaps (AVAPS dropsonde D-file), "
                                      "dropsonde-nc (ASPEN dropsonde netCDF; airdrop[era5]), altus-metrum (TeleMega "
                                      "CSV), cats (CATS flight CSV, with --gnss), eoss (EOSS balloon tracker CSV), "
                                      "wyoming (University of Wyoming sounding text) or era5 (ERA5 pressure levels, "
                                      "with --latitude, --longitude and --time)."),
    file: Path = typer.Argument(..., metavar="FILE", help="The source file (cats: the flight CSV, and the GNSS CSV "
                                "with --gnss; era5: also --latitude, --longitude and --time)."),
    out: Out = ...,
    gnss: Optional[Path] = typer.Option(None, "--gnss", metavar="FILE", help="CATS GNSS CSV."),
    latitude: Optional[float] = typer.Option(None, "--latitude", metavar="DEG", help="ERA5: latitude, deg."),
    longitude: Optional[float] = typer.Option(None, "--longitude", metavar="DEG", help="ERA5: longitude, deg."),
    time: Optional[str] = typer.Option(None, "--time", metavar="ISO", help="ERA5: ISO time, e.g. 2023-10-13T12:00."),
    vehicle: Optional[Path] = typer.Option(None, "--vehicle", metavar="FILE", help="Rockets: vehicle description YAML (mass_kg, "
                                           "drogue/main cd and size, main.deploy_agl_m, ground_altitude_m, ...)."),
    set_: Optional[List[str]] = typer.Option(None, "--set", metavar="KEY=VALUE", help="Rockets: KEY=VALUE on the vehicle description, "
                                             "e.g. mass_kg=9.2 or main.deploy_agl_m=457 (repeatable)."),
    atmosphere: Optional[Path] = typer.Option(None, "--atmosphere", metavar="FILE", help="Rockets: the day's atmosphere.csv "
                                              "(from import era5/wyoming) for geometric heights and the scenario."),
    imu: Optional[Path] = typer.Option(None, "--imu", metavar="FILE", help="cats: the flight's imu.csv (ts,id,Ax,Ay,Az,"
                                       "Gx,Gy,Gz): specific force and rates on the body axes into measured.parquet "
                                       "(needs --imu-axes)."),
    imu_axes: Optional[str] = typer.Option(None, "--imu-axes", metavar="BX,BY,BZ", help="cats: the board axes along the "
                                           "body's x (nose), y (right) and z (down), e.g. +z,+y,-x; the log does not "
                                           "say how the board is mounted."),
    dem: Optional[Path] = typer.Option(None, "--dem", metavar="FILE", help="Flights: a DEM (GeoTIFF or netCDF); the "
                                       "summary's ground_under_landing gives its ground under the last fix beside the "
                                       "log's height."),
    dem_datum: str = typer.Option("egm96", "--dem-datum", metavar="DATUM", help="Vertical datum of --dem: egm96 (SRTM, "
                                  "NASADEM), egm2008 (Copernicus GLO-30) or ellipsoid."),
    overwrite: Overwrite = False,
    quiet: Quiet = False,
    verbose: Verbose = False,
    json_: Json = False,
) -> None:
    """Read a flight log, dropsonde or weather file into measured.parquet, atmosphere.csv, wind.csv and scenario.yaml."""
    from .importers import run_import
    from .scenario.overrides import parse_overrides
    from .scenario.yaml12 import dumps

    ui = Ui(quiet, verbose, json_)
    summary = run_import(kind.value, file, out, gnss=gnss, latitude_deg=latitude, longitude_deg=longitude, time=time,
                         vehicle=vehicle, sets=parse_overrides(set_) or None, atmosphere=atmosphere,
                         overwrite=overwrite, dem=dem, dem_datum=dem_datum, imu=imu, imu_axes=imu_axes)
    ui.result(summary, dumps(summary, default_flow_style=None, width=110).rstrip("\n"))
    if summary.get("placeholders"):
        typer.echo(f"placeholders in scenario.yaml (not in the data, not given): {', '.join(summary['placeholders'])}",
                   err=True)


@app.command()
def montecarlo(
    scenario: ScenarioArg = None,
    n: int = typer.Option(1000, "-n", "--samples", metavar="N", help="Number of samples."),
    seed: Seed = 0,
    jobs: Jobs = 1,
    out: Out = ...,
    backend: BackendOpt = "threads",
    scheduler: Scheduler = None,
    resume: bool = typer.Option(False, "--resume", help="Complete an interrupted run in --out, keeping its finished chunks."),
    keep_chunks: bool = typer.Option(False, "--keep-chunks", help="Keep --out/chunks after the run (by default they are "
                                     "removed once samples.parquet holds them)."),
    plots: Plots = False,
    set_: Sets = None,
    quiet: Quiet = False,
    chunk_size: Optional[int] = typer.Option(None, "--chunk-size", metavar="N", help="Samples per chunk (one compiled call, one chunk file)."),
    overwrite: Overwrite = False,
    ejection_event: Optional[str] = typer.Option(None, "--ejection-event", metavar="EVENT", help="Event whose angle of attack is summarised "
                                                 "(default: the one deploying parachute 'test', else the first pitot trigger)."),
    solver: Solver = None,
    sampler: Sampler = typer.Option("random", "--sampler", help="random | sobol (scrambled Sobol', sample i fixed by "
                                    "(seed, i)) | lhs (Latin hypercube: its strata depend on -n)."),
    until_cep_ci: Optional[float] = typer.Option(None, "--until-cep-ci", metavar="PCT", help="Fly rounds of samples "
                                                 "until the CEP's bootstrap 95 % interval half-width is within PCT % of "
                                                 "the CEP (at most -n samples)."),
    total_effects: Optional[int] = typer.Option(None, "--total-effects", metavar="N", help="Also fly a Saltelli design "
                                                "of N (k + 2) flights (N a power of two) for total-effect Sobol' indices "
                                                "in summary.json (needs airdrop[sensitivity])."),
    verbose: Verbose = False,
    json_: Json = False,
) -> None:
    """Landing dispersion under the scenario's dispersions: (Cao & Wei 2020, section 3).

    Writes samples.parquet (a row per sample: dispersed inputs, landing point, miss distance, state at
    each event), summary.json (CEP estimates, per-axis statistics and normality, ellipses, angle of
    attack at ejection, sensitivity), report.md (our figures beside the paper's) and, with --plots,
    Figures 9-14 as PNG. Finished chunks are written to --out/chunks as they fly, so Ctrl-C keeps them
    and --resume completes the run; they are removed once assembled (unless --keep-chunks).
    """
    single_threaded_blas()
    os.environ.setdefault("ARROW_DEFAULT_MEMORY_POOL", "system")  # freed table memory goes back to the OS
    from . import _gc

    # no collector passes over the imports before the first flight: the runner resumes it once its statistics
    # stack is imported (and the finally below does, whatever happens)
    _gc.pause()
    from .errors import SimulationError
    from .montecarlo.runner import run_montecarlo

    ui = Ui(quiet, verbose, json_)
    try:
        s = run_montecarlo(scenario, out, n, seed, jobs, backend.value, scheduler, resume, plots, with_solver(set_, solver),
                           quiet or json_, chunk_size, overwrite, ejection_event, sampler=sampler.value,
                           until_cep_ci=until_cep_ci, total_effects=total_effects, verbose=verbose,
                           keep_chunks=keep_chunks)
    except SimulationError as exc:
        ui.fail(str(exc))
    finally:
        _gc.resume()
    warn_flown(s)
    if s["n_failed"] == s["n"]:
        ui.result(s)
        ui.fail(f"every sample failed ({s['failures']}); results in {out}")
    md = s["miss_distance"]
    cep = f"{s['cep_m']:.1f} m" if s["cep_m"] is not None else "n/a"
    mean = f"{md['mean_m']:.1f} m" if md["mean_m"] is not None else "n/a"
    ui.result(s, f"{s['n']} samples ({s['n_failed']} failed) in {s['_run']['wall_s']:.1f} s: CEP {cep}, mean miss distance "
              f"{mean}; results in {out}/ (samples.parquet, summary.json, report.md{', *.png' if plots else ''})")
    if resume:
        ui.say(f"resumed: {s['_run']['chunks_reused']} of {s['_run']['chunks']} chunks reused, "
               f"{s['_run']['chunks'] - s['_run']['chunks_reused']} flown")
    else:
        ui.detail(f"  chunks: {s['_run']['chunks']} ({s['_run']['chunks_reused']} reused)")
    st = s.get("stopping")
    if st:
        hw = "n/a" if st["half_width_pct"] is None else f"{st['half_width_pct']:.2f} %"
        ui.say(f"--until-cep-ci: {st['reason']} after {st['n_flown']} samples (CEP 95 % interval half-width {hw}, "
               f"target {st['target_half_width_pct']:g} %)")


@app.command()
def diagnose(
    scenario: ScenarioArg = None,
    data: List[Path] = typer.Option(..., "--data", metavar="FILE", help="Measured data: CSV or Parquet with time_s and trajectory "
                                    "channels (repeatable: several flights, diagnosed together)."),
    scenarios: Optional[List[Path]] = typer.Option(None, "--scenario", metavar="FILE", help="Scenario of a flight (repeatable: one for "
                                                   "all flights or one per --data, in order; instead of SCENARIO)."),
    channel: Optional[List[str]] = typer.Option(None, "--channel", metavar="NAME", help="Channel to compare (repeatable; default: all in the data)."),
    set_: Sets = None,
    seed: Optional[int] = typer.Option(None, "--seed", hidden=True,
                                       help="Accepted and ignored (diagnose draws no random numbers); to be removed."),
    out: Out = ...,
    sigma: Sigmas = None,
    explanations: Optional[int] = typer.Option(None, "--explanations", min=1, max=10, metavar="K",
                                               help="After each round every accepted effect is taken out and swapped "
                                               "for each of the K most probable other candidates (default 3); a "
                                               "larger K searches wider and costs more fits."),
    jobs: Jobs = -1,
    backend: BackendOpt = "threads",
    scheduler: Scheduler = None,
    plots: Plots = False,
    overwrite: Overwrite = False,
    quiet: Quiet = False,
    verbose: Verbose = False,
    json_: Json = False,
) -> None:
    """Find what the model gets wrong against measured data, name the cause, extend the model and measure the gain.

    Candidates: wind, vertical_air, atmosphere, humidity, drag_coefficient, drag_law, apparent_mass,
    inflation, riser_elasticity, mass, height_reference, sensor_lag and sensor_bias. Each is fitted
    and judged by the instrument's own noise (read off the record, or --sigma): identified by the
    data, plausible (within 4.5 prior sigmas of the scenario's value; priors from the scenario's
    dispersions: or documented defaults), very strong evidence, a held-out gain of two standard
    errors on blocks that cover every stage, and for a sensor fault the same value on both halves of
    the record. Whole explanations are built stepwise with removals and swaps and scored by one
    number; the report gives their posterior probabilities, the equivalent explanations with the
    measurement that would separate them, and the misfit left by stage, altitude band and channel.
    With several --data the hardware effects are shared across the flights. Writes diagnosis.json,
    report.md and scenario_extended.yaml (one per flight when several:
    scenario_extended_<data file stem>.yaml).

    Example: airdrop diagnose sonde/scenario.yaml --data sonde/measured.parquet --channel altitude_m
    --channel north_m --channel east_m --out diag
    """
    from .diagnose.diagnosis import run_diagnose
    from .errors import InputError

    if scenario is not None and scenarios:
        raise InputError("diagnose: give the scenario either as SCENARIO or with --scenario, not both")
    ui = Ui(quiet, verbose, json_)
    if seed is not None:
        typer.echo("warning: diagnose --seed has no effect (the diagnosis draws no random numbers); it will be removed",
                   err=True)
    scen = list(scenarios) if scenarios else scenario
    with Progress("diagnose", mode=progress_mode(quiet or json_, verbose)) as bar:
        res = run_diagnose(scen, list(data), channel, set_, 0, out, plots, overwrite, sigma, progress=bar.printer(),
                           explanations=explanations, backend=backend.value, jobs=jobs, scheduler=scheduler)
    warn_flown(res)
    left = res.get("unexplained") or {}
    ui.result(res, f"cause: {res['cause']}; effects: {', '.join(e['effect'] for e in res['effects']) or 'none'}; "
              f"RMSE ratio {res['gain']['rmse_ratio']:.3g} (held-out {res['gain']['holdout_rmse_ratio']:.3g})"
              + ("" if left.get("at_noise", True) else f"; misfit left above the noise in {len(left['segments'])} "
                 "stage(s)/band(s) (report.md)"),
              outputs_line(out, ["diagnosis.json", "report.md", *res["extended_scenarios"]]))


@app.command()
def identify(
    scenario: ScenarioArg = None,
    data: Optional[Path] = typer.Option(None, "--data", metavar="FILE", help="Measured data: CSV or Parquet with time_s (s from release) "
                                        "and trajectory channels (required unless the scenario's identification: "
                                        "section names its data:)."),
    param: Optional[List[str]] = typer.Option(None, "--param", metavar="PATH=LO:HI", help="Parameter to identify and its search box: "
                                              "PATH=LO:HI (repeatable), e.g. parachutes.test.cd=0.5:1.0."),
    channel: Optional[List[str]] = typer.Option(None, "--channel", metavar="NAME", help="Measured channel to fit (repeatable), e.g. "
                                                "v_up_mps or force_n."),
    window: Optional[str] = typer.Option(None, "--window", metavar="START:END", help="Fit window START:END, s from release (default: all data)."),
    set_: Sets = None,
    seed: Optional[int] = typer.Option(None, "--seed", help="GA seed (stage i uses seed + i; default 0)."),
    out: Out = ...,
    plots: Plots = False,
    population: Optional[int] = typer.Option(None, "--population", help="GA population (paper: 100)."),
    generations: Optional[int] = typer.Option(None, "--generations", help="GA generations (paper: 100)."),
    crossover: Optional[float] = typer.Option(None, "--crossover", help="GA crossover probability (paper: 0.7)."),
    mutation: Optional[float] = typer.Option(None, "--mutation", help="GA mutation probability per bit (paper: 0.001)."),
    sigma: Sigmas = None,
    jobs: Optional[int] = typer.Option(None, "--jobs", "-j", help="Worker processes for the simulations (default: up to 2)."),
    overwrite: Overwrite = False,
    quiet: Quiet = False,
    verbose: Verbose = False,
    json_: Json = False,
) -> None:
    """Identify scenario parameters from measured data: genetic algorithm, then least squares (Cao & Wei 2020, 4.2).

    One stage from --param/--channel/--window, or the stages of the scenario's identification:
    section in order (each later stage flies with the earlier stages' values). Writes identified.json
    (values, 95 % intervals, std, correlations, rmse per channel, evaluations, windows) and fit.parquet
    (time_s; per channel measured, simulated, residual); --plots adds fit and residual figures.
    """
    from .identify.job import run_identify

    ui = Ui(quiet, verbose, json_)
    ga = {"population": population, "generations": generations, "crossover": crossover, "mutation": mutation}
    with Progress("identify", mode=progress_mode(quiet or json_, verbose)) as bar:
        res = run_identify(scenario, data, param, channel, window, set_, seed, out, plots, ga, sigma, overwrite,
                           n_jobs=jobs, progress=bar.printer())
    warn_flown(res)
    rmse = ", ".join(f"{c} {v:.4g}" for c, v in res["rmse"].items() if v is not None)
    ui.result(res, *(f"{name} = {v['value']:.6g} (95% {v['ci95'][0]:.6g} .. {v['ci95'][1]:.6g})"
                     for name, v in res["parameters"].items()),
              f"rmse: {rmse}; {res['evaluations']} flights in {res['elapsed_s']:.1f} s; results in {out}/ "
              f"(identified.json, fit.parquet{', *.png' if plots else ''})")


def _pair(text: Optional[str], option: str, what: str) -> Optional[tuple]:
    """Parse 'A,B' into two finite floats, or exit 2 naming the option."""
    import math

    from .errors import InputError

    if text is None:
        return None
    parts = text.split(",")
    try:
        vals = tuple(float(v) for v in parts)
    except ValueError:
        vals = ()
    if len(vals) != 2 or not all(math.isfinite(v) for v in vals):
        raise InputError(f"{option} {text!r}: expected {what}")
    return vals


@app.command()
def plan(
    scenario: ScenarioArg = None,
    target: Optional[str] = typer.Option(None, "--target", metavar="LAT,LON", help="Target LAT,LON in degrees (WGS-84)."),
    target_ne: Optional[str] = typer.Option(None, "--target-ne", metavar="NORTH,EAST", help="Target NORTH,EAST in m from the scenario's release "
                                            "position, e.g. --target-ne 2000,0."),
    zone: Optional[Path] = typer.Option(None, "--zone", metavar="FILE", help="Drop zone: GeoJSON Polygon/MultiPolygon (lon, lat)."),
    radius: Optional[float] = typer.Option(None, "--radius", metavar="M", help="Drop zone: circle of this radius around the target, m."),
    n: int = typer.Option(1000, "-n", "--samples", metavar="N", help="Monte Carlo samples per landing cloud."),
    seed: Seed = 0,
    out: Out = ...,
    plots: Plots = False,
    p_min: float = typer.Option(0.9, "--p-min", metavar="P", help="Probability (0-1) that defines the release window: the release points from which the landing is in the zone with at least this probability."),
    wind_error: float = typer.Option(0.0, "--wind-error-mps", help="Forecast wind error: sigma of each horizontal "
                                     "component of a wind vector constant over the descent, m/s."),
    jobs: Jobs = 1,
    centre: Centre = typer.Option("mean", "--centre", help="Landing centre put on the target: mean or median."),
    grid: int = typer.Option(100, "--grid", help="Points per side of the probability grid of the window."),
    tol_m: float = typer.Option(10.0, "--tol-m", help="Iterative route: stop when the centre lands this close to the target, m."),
    max_iter: int = typer.Option(10, "--max-iter", help="Iterative route: most re-flights."),
    weather_grid: Optional[Path] = typer.Option(None, "--weather-grid", metavar="FILE", help="Gridded weather (ERA5 pressure levels) "
                                                "that varies in space: takes the iterative route."),
    weather_time: Optional[str] = typer.Option(None, "--weather-time", metavar="ISO", help="UTC time of the drop in --weather-grid (ISO 8601)."),
    max_offset_km: float = typer.Option(50.0, "--max-offset-km", metavar="KM", help="How far from the scenario's release "
                                        "position the aircraft may release, km: a target beyond 5 nominal drifts plus "
                                        "this is refused as a likely typing error (latitude and longitude swapped)."),
    profile_at: ProfileAt = typer.Option("release", "--profile-at", help="Iterative route: take the profile at the 'release' "
                                   "point, or each level where the nominal 'descent' crosses it."),
    set_: Sets = None,
    overwrite: Overwrite = False,
    quiet: Quiet = False,
    verbose: Verbose = False,
    json_: Json = False,
) -> None:
    """Plan a drop: the release point that puts the landing centre on the target, the probability of
    landing in the zone (Wilson 95 % interval, with and without the wind error) and the release window.

    Release heading, speed and altitude come from the scenario (and --set). Writes plan.json,
    plan.geojson (with a geodetic reference), report.md and, with --plots, plan.png.
    """
    single_threaded_blas()
    from .errors import SimulationError
    from .plan.job import PlanOptions, run_plan

    ui = Ui(quiet, verbose, json_)
    opts = PlanOptions(out=out, scenario=scenario, overrides=set_, target_latlon=_pair(target, "--target", "LAT,LON in degrees"),
                       target_ne=_pair(target_ne, "--target-ne", "NORTH,EAST in metres"), zone_path=zone, radius_m=radius,
                       n=n, seed=seed, p_min=p_min, wind_error_mps=wind_error, jobs=jobs, centre=centre.value, cells=grid,
                       tol_m=tol_m, max_iter=max_iter, weather_grid=weather_grid, weather_time=weather_time,
                       profile_at=profile_at.value, plots=plots, overwrite=overwrite, max_offset_km=max_offset_km)
    try:
        with Progress("plan", mode=progress_mode(quiet or json_, verbose)) as bar:
            opts.progress = bar.printer()
            res = run_plan(opts)
    except SimulationError as exc:
        ui.fail(str(exc))
    warn_flown(res)
    if "geojson" in res:
        typer.echo(f"note: plan.geojson {res['geojson']}", err=True)
    rp, p, po, w = res["release_point"], res["probability"], res["probability_without_wind_error"], res["window"]
    where = f" ({rp['latitude_deg']:.6f}, {rp['longitude_deg']:.6f})" if rp["latitude_deg"] is not None else ""
    ui.result(res, f"release at north {rp['north_m']:.1f} m, east {rp['east_m']:.1f} m{where} ({res['route']['name']} route); "
              f"P(zone) {100 * p['p']:.1f} % [{100 * p['ci95'][0]:.1f}, {100 * p['ci95'][1]:.1f}], without wind error "
              f"{100 * po['p']:.1f} %; window P >= {w['p_min']:g}: {w['area_m2'] / 1e6:.3f} km2",
              f"results in {out}/ ({', '.join(res['outputs'])})")
    if res["route"]["name"] == "iterative" and not res["route"]["converged"]:
        typer.echo(f"error: the iteration did not converge to --tol-m {tol_m:g} m (miss {res['route']['miss_m']:.1f} m "
                   f"after {res['route']['flights']} flights); results are for the last candidate", err=True)
        sys.exit(1)


@app.command()
def export(
    fmt: ExportFormat = typer.Argument(..., metavar="FORMAT", help="geojson | kml | csv"),
    results: Path = typer.Argument(..., metavar="RESULTS_DIR", help="The --out folder of `airdrop simulate` or `airdrop montecarlo`."),
    out: Path = typer.Option(..., "--out", metavar="FILE", help="File to write."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace --out if it exists."),
    quiet: Quiet = False,
    verbose: Verbose = False,
    json_: Json = False,
) -> None:
    """Put results on a map: the trajectory line, release and landing points, the landing points of every
    sample, the dispersion ellipses and the CEP circle (GeoJSON RFC 7946, KML 2.2 or CSV; needs
    release.latitude_deg/longitude_deg in the scenario)."""
    from .output.export import export as run

    ui = Ui(quiet, verbose, json_)
    res = run(fmt.value, results, out, overwrite)
    ui.result(res, f"{res['kind']} results exported as {fmt.value} to {out} ("
              + ", ".join(f"{v} {k}" for k, v in res["features"].items()) + ")")


def interrupted_text(exc: KeyboardInterrupt, argv: list[str] | None = None) -> str:
    """What Ctrl-C leaves: what was kept and the command that resumes (``Interrupted``), else that the
    results, written at the end of a command and atomically, were not written."""
    import shlex

    from .errors import Interrupted

    if not isinstance(exc, Interrupted):
        return "interrupted: no results were written (a command writes its results at its end, each file atomically)"
    text = f"interrupted: {exc.kept}"
    if exc.resumable:
        args = [a for a in (sys.argv[1:] if argv is None else argv) if a != "--overwrite"]
        text += f"; resume with: airdrop {shlex.join(args + ([] if '--resume' in args else ['--resume']))}"
    return text


def main() -> None:
    """Console entry point with the exit-code contract: 0 ok, 2 bad input, 1 internal error; no traceback."""
    try:
        _main()
    finally:
        from . import _gc

        _gc.freeze_at_exit()  # the process ends here: no shutdown pass of the collector over every object


def _main() -> None:
    """:func:`main` without the collector freeze: run the command, map its outcome to the exit code."""
    from .errors import InputError, SimulationError

    try:
        # without standalone mode click returns (not raises) the code of a typer.Exit
        rc = app(standalone_mode=False, prog_name="airdrop")
    except InputError as exc:
        typer.echo(f"error: {exc}", err=True)
        sys.exit(2)
    except SimulationError as exc:
        typer.echo(f"error: {exc}", err=True)
        sys.exit(1)
    except KeyboardInterrupt as exc:
        typer.echo(interrupted_text(exc), err=True)
        sys.exit(130)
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
    if rc == 130:  # typer returns Ctrl-C as this code, without the exception
        from .errors import Interrupted

        typer.echo(interrupted_text(Interrupted.last or KeyboardInterrupt()), err=True)
    sys.exit(rc if isinstance(rc, int) else 0)


def __getattr__(name: str):
    """``airdrop.cli.command``: the click command behind the Typer app, built on first use, so that
    mkdocs-click can document the CLI without slowing down ``airdrop --help`` (the entry point is :func:`main`)."""
    if name == "command":
        return typer.main.get_command(app)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


if __name__ == "__main__":
    main()
