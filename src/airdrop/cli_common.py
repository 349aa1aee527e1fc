"""What every ``airdrop`` command shares: option definitions, choice enums, output and the scenario loader.

A command is one function in :mod:`airdrop.cli` whose parameters use these definitions
(``quiet: Quiet = False``) and whose body calls a job and then :meth:`Ui.result`. Output rules:

* stdout carries the result: a few human lines, or with ``--json`` the summary as strict JSON and
  nothing else (for CI); ``-q`` prints no human lines (``--json`` still prints its JSON);
* stderr carries progress (when it is a terminal, or always with ``-v``) and errors;
* exit codes: 0 ok, 2 bad input (usage errors too), 1 internal error or a run that could not complete.
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Annotated, Callable, List, NoReturn, Optional

import typer

from .importers import KINDS
from .output.progress import Progress, progress_mode  # noqa: F401  (the commands' progress, re-exported)


def choices(name: str, values) -> type[Enum]:
    """A str Enum of ``values`` (so ``--help`` lists them and click rejects others with exit 2)."""
    return Enum(name, {v: v for v in values}, type=str)


ImportKind = choices("ImportKind", KINDS)
Backend = choices("Backend", ("threads", "loky", "dask"))  # as montecarlo.execution.BACKENDS
SolverMethod = choices("SolverMethod", ("auto", "explicit", "rosenbrock"))  # as scenario.schema.Solver.method
ExportFormat = choices("ExportFormat", ("geojson", "kml", "csv"))
Sampler = choices("Sampler", ("random", "sobol", "lhs"))  # as montecarlo.sampling accepts
Centre = choices("Centre", ("mean", "median"))  # plan: the landing centre put on the target
ProfileAt = choices("ProfileAt", ("release", "descent"))  # plan: where the gridded weather is read

# The options several commands share, each defined once. Their names, defaults and help are a contract
# (users' scripts depend on them). A command declares one as ``quiet: Quiet = False``.
ScenarioArg = Annotated[Optional[Path], typer.Argument(
    metavar="SCENARIO", show_default=False,
    help="Scenario YAML file (default: the packaged paper_airdrop.yaml).")]
Sets = Annotated[Optional[List[str]], typer.Option(
    "--set", metavar="PATH=VALUE",
    help="Override a scenario value: PATH=VALUE (repeatable), list items by name, e.g. parachutes.main.cd=0.7 "
    "or sequence.test_eject.when.dynamic_pressure_pa=800; `airdrop params` lists the paths.")]
Out = Annotated[Path, typer.Option(
    "--out", metavar="DIR", help="Output folder (must not already hold results unless --overwrite).")]
Overwrite = Annotated[bool, typer.Option("--overwrite", help="Replace results already in --out.")]
Plots = Annotated[bool, typer.Option("--plots", help="Also write PNG figures.")]
Quiet = Annotated[bool, typer.Option(
    "--quiet", "-q", help="Print nothing but errors (and the --json output); no progress.")]
Verbose = Annotated[bool, typer.Option(
    "--verbose", "-v", help="More detail, and progress on stderr even when it is not a terminal.")]
Json = Annotated[bool, typer.Option(
    "--json", help="Print the summary as JSON on stdout and nothing else there (for CI).")]
Solver = Annotated[Optional[SolverMethod], typer.Option(
    "--solver", show_default=False,
    help="Integration method: auto (Dormand-Prince, switching to Rosenbrock where the flight turns stiff), "
    "explicit or rosenbrock (shortcut for --set solver.method=...).")]
Seed = Annotated[int, typer.Option(
    "--seed", metavar="INT", help="Run seed; sample i depends on (seed, i) only.")]
Jobs = Annotated[int, typer.Option("--jobs", "-j", metavar="N", help="Local workers (-1: all cores).")]
BackendOpt = Annotated[Backend, typer.Option(
    "--backend", help="Where the flights are flown: threads (this process; the default), loky (local processes) or "
    "dask (a cluster, airdrop[dask]: --scheduler). The results do not depend on it.")]
Scheduler = Annotated[Optional[str], typer.Option(
    "--scheduler", metavar="ADDR", show_default=False,
    help="Dask scheduler address, e.g. tcp://host:8786 (default with --backend dask: a local cluster of --jobs workers).")]
Sigmas = Annotated[Optional[List[str]], typer.Option(
    "--sigma", metavar="CHANNEL=VALUE",
    help="Known noise of a channel: CHANNEL=VALUE in its units (repeatable; default: estimated from the residuals).")]


def single_threaded_blas() -> None:
    """Run numpy's BLAS on one thread (unless the user set it): the statistics' small least-squares calls
    run ~20x slower with BLAS threads competing with the flight workers."""
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def echo_json(obj) -> None:
    """Print ``obj`` as strict JSON (NaN -> null, numpy scalars as numbers) on stdout."""
    from .output.io import _clean_nan, _json_default

    typer.echo(json.dumps(_clean_nan(json.loads(json.dumps(obj, default=_json_default))), indent=2))


@dataclass
class Ui:
    """A command's output settings (``-q``, ``-v``, ``--json``)."""

    quiet: bool = False
    verbose: bool = False
    json: bool = False

    def __post_init__(self):
        if self.quiet and self.verbose:
            from .errors import InputError

            raise InputError("-q/--quiet and -v/--verbose exclude each other")

    def progress(self) -> Callable[[str], None] | None:
        """A progress printer (stderr), or None when progress is off."""
        if self.quiet or not (self.verbose or sys.stderr.isatty()):
            return None
        return lambda msg: typer.echo(msg, err=True)

    def say(self, *lines: str) -> None:
        """Human result lines on stdout (not with -q or --json)."""
        if not (self.quiet or self.json):
            for line in lines:
                typer.echo(line)

    def detail(self, *lines: str) -> None:
        """Lines printed only with -v (on stdout, not with --json)."""
        if self.verbose:
            self.say(*lines)

    def result(self, summary, *lines: str) -> None:
        """The command's result: ``summary`` as JSON with --json, else ``lines``."""
        if self.json:
            echo_json(summary)
        else:
            self.say(*lines)

    def fail(self, message: str, code: int = 1) -> NoReturn:
        """Print ``error: message`` on stderr and exit with ``code`` (always shown, also with -q)."""
        typer.echo(f"error: {message}", err=True)
        sys.exit(code)  # not typer.Exit: main() runs click with standalone_mode=False, which returns its code


def warn_flown(summary: dict) -> None:
    """Warnings on stderr about what a command flew that the user may not know (also with -q): the
    scenario's placeholders (guesses an import wrote), events that never fired, what reading the data
    left out. Each is also in the command's JSON output (``placeholders``, ``events_never_fired``,
    ``data_notes``)."""
    left = summary.get("placeholders") or []
    if left:
        typer.echo(f"warning: flown with {len(left)} placeholder value(s), guesses not measured nor given: "
                   f"{', '.join(left)} (give them with --set PATH=VALUE or import with --vehicle FILE; "
                   "`airdrop validate --strict` refuses such a scenario)", err=True)
    silent = summary.get("events_never_fired") or []
    if silent:
        where = " in any sample" if "events_fired_share" in summary else ""
        typer.echo(f"warning: event(s) that never fired{where}: {', '.join(silent)} (check their triggers: "
                   "`airdrop validate` names them)", err=True)
    for note in summary.get("data_notes") or []:
        typer.echo(f"warning: {summary.get('data', 'data')}: {note}", err=True)


def with_solver(set_: list[str] | None, solver) -> list[str] | None:
    """``--set`` items with ``--solver METHOD`` added as ``solver.method=METHOD``."""
    if solver is None:
        return set_
    return [*(set_ or []), f"solver.method={solver.value}"]


def _load(scenario: Path | None, set_: list[str] | None):
    """The one scenario loader of the CLI: (Scenario, base folder, compiled scenario)."""
    from .scenario import load_scenario
    from .scenario.compile import compile_scenario

    scen, base, _ = load_scenario(scenario, set_)
    return scen, base, compile_scenario(scen, base)


def outputs_line(out: Path, names: list[str]) -> str:
    """'results in OUT/ (a, b, c)'."""
    return f"results in {out}/ ({', '.join(names)})"
