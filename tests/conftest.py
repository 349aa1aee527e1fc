"""Shared test helpers: scenario builders and CLI runners (in this process, or a real subprocess)."""

from __future__ import annotations

import copy
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT / "validation" / "data"  # the real records, in the repository (see its README)

# The reference drop: 100 kg under one 25 m2 main, vertical release at 3 km.
REFERENCE_DROP = {
    "name": "reference-drop",
    "environment": {"ground_altitude_m": 0, "atmosphere": {"model": "us76", "temperature_offset_k": 0}, "wind": {"model": "none"}},
    "vehicle": {"mass_kg": 100, "inertia_kgm2": [10, 20, 20], "reference_area_m2": 0.01, "cd": 0.0},
    "release": {"altitude_m": 3000, "speed_mps": 10, "flight_path_deg": -90, "heading_deg": 0},
    "parachutes": [{"name": "main", "cd": 0.8, "area_m2": 25, "offset_m": 5, "inflation": {"model": "instant"},
                    "unloading": {"initial_ratio": 1.0, "recovery_time_s": 1.0}, "apparent_mass": {"model": "canopy"}}],
    "sequence": [{"name": "open", "when": {"time_s": 0}, "deploy": ["main"]}],
}


def reference_drop(**changes) -> dict:
    """A deep copy of the reference drop with dotted-path changes applied."""
    from airdrop.scenario import set_path

    data = copy.deepcopy(REFERENCE_DROP)
    for key, value in changes.items():
        set_path(data, key.replace("__", "."), value)
    return data


def write_yaml(path: Path, data: dict) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def run_process(*args, cwd=None, timeout=300):
    """Run `python -m airdrop ARGS` in a subprocess and return the CompletedProcess (text): for the tests
    of the process boundary itself (the exit code and stderr of the real entry point, a kill, a resume)."""
    env = dict(os.environ)
    env.pop("AIRDROP_DEBUG", None)
    return subprocess.run([sys.executable, "-m", "airdrop", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout, env=env)


def run_cli(*args, cwd=None, timeout=300):
    """Run `airdrop ARGS` in this process, as the console entry point does (``airdrop.cli._main``: the same
    exit-code mapping and messages), and return a CompletedProcess (text stdout and stderr).

    Typer's CliRunner isolation swaps stdin/stdout/stderr and the environment for the call; a fresh
    process would pay ~1.5 s of imports and kernel loading per call. ``timeout`` is accepted for the
    callers of :func:`run_process` and not enforced here."""
    import gc

    from typer.testing import CliRunner

    from airdrop import cli

    argv = ["airdrop", *map(str, args)]
    old_argv, old_cwd, old_env, collecting = sys.argv, os.getcwd(), dict(os.environ), gc.isenabled()
    code = 0
    try:
        with CliRunner().isolation(env={"AIRDROP_DEBUG": None}) as (out, err, _):
            sys.argv = argv
            if cwd is not None:
                os.chdir(cwd)
            try:
                cli._main()
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else 0 if exc.code is None else 1
                if not isinstance(exc.code, int | None):  # sys.exit("text"): the interpreter prints it
                    print(exc.code, file=sys.stderr)
            finally:
                sys.stdout.flush()
                sys.stderr.flush()
            stdout, stderr = out.getvalue().decode(), err.getvalue().decode()
    finally:
        sys.argv = old_argv
        os.chdir(old_cwd)
        os.environ.clear()
        os.environ.update(old_env)  # the commands' os.environ.setdefault(...) stays inside the call
        gc.unfreeze()  # a command's collector pause freezes what is alive; the test process goes on collecting it
        if collecting:
            gc.enable()
    return subprocess.CompletedProcess(argv, code, stdout, stderr)


# Tests that take seconds each on the CI machine (2 cores) besides the CLI runs: the diagnoses (fits of
# many flights), process pools, subprocesses (the README's shell blocks too), long fits and the DOP853
# references of the long balloon descents
SLOW_MODULES = ("tests/test_diagnose.py", "tests/validation/test_diagnose_dropsonde.py", "tests/test_readme.py")
SLOW_TESTS = (
    "tests/test_reference_accuracy.py::test_balloon_descent_matches_dop853_reference",
    "tests/test_shared_files.py::test_every_command_output_is_readable_by_the_group",
    "tests/test_api.py::test_diagnose_api_writes_what_it_returns",
    "tests/test_api.py::test_command_modules_stay_callable_in_any_import_order",
    "tests/test_design_loads.py::test_montecarlo_design_loads_from_the_table",
    "tests/test_identify.py::test_interval_coverage_of_the_cd_stage",
    "tests/test_montecarlo.py::test_dask_worker_processes_give_the_same_table",
    "tests/test_montecarlo.py::test_resume_after_kill_9",
    "tests/test_montecarlo.py::test_loky_processes_give_the_same_table",
    "tests/test_montecarlo.py::test_cli_runs_quietly_without_a_terminal_and_guards_its_output",
)


def _is_slow(item) -> bool:
    fn = getattr(item, "function", None)
    if fn is not None and {"run_cli", "run_process"} & set(fn.__code__.co_names):  # a whole CLI command
        return True
    path = item.nodeid.split("::")[0]
    return path in SLOW_MODULES or item.nodeid.split("[")[0] in SLOW_TESTS


# `make test` runs the suite on two pytest-xdist workers with --dist loadgroup. The tests of a module whose
# module-scoped fixture flies something expensive go to one worker (one group), so the fixture is built
# once; every other test goes wherever a worker is free.
SHARED_FIXTURE_MODULES = (
    "tests/test_montecarlo.py",  # ref: a 200-sample run with figures
    "tests/test_geo_export.py",  # a flight and a Monte Carlo run, exported by every test
    "tests/test_identify.py",  # the synthetic drop test
    "tests/test_dispersion.py",
    "tests/test_parallel.py",
    "tests/validation/test_validation_rockets.py",  # each rocket flown once
    "tests/validation/test_validation_dropsonde.py",
    "tests/validation/test_prometheus_opening.py",
)
# The longest tests start first, so that no worker is left with one of them at the end while the other
# idles (each takes minutes on the CI machine; test_diagnose.py's module as a whole too).
FIRST = ("tests/test_diagnosis_accuracy.py", "tests/test_diagnose.py", "tests/validation/test_diagnose_dropsonde.py",
         "tests/test_api.py::test_identify_api_equals_cli")


def _starts_first(item) -> int:
    for rank, prefix in enumerate(FIRST):
        if item.nodeid.startswith(prefix):
            return rank
    return len(FIRST)


def pytest_collection_modifyitems(config, items):
    """Mark ``slow`` every test that runs a whole CLI command (it calls ``run_cli`` or ``run_process``) and the
    long ones above: ``make test-fast`` leaves them out, ``make test`` runs them. Put the tests of a module
    with an expensive shared fixture in one xdist group, and the longest tests first (a stable sort: the
    order is the same on every worker, as xdist requires)."""
    for item in items:
        if _is_slow(item):
            item.add_marker(pytest.mark.slow)
        path = item.nodeid.split("::")[0]
        if path in SHARED_FIXTURE_MODULES:
            item.add_marker(pytest.mark.xdist_group(path))
    items.sort(key=_starts_first)


def pytest_configure(config):
    """In the xdist controller (or a run without xdist), before any worker starts: import ``airdrop.core``,
    which drops numba's on-disk cache when a core source changed since it was written. Done here once, the
    workers never race to delete a cache another is writing; after ``make install`` (which compiles the
    kernels) nothing is dropped and the workers only read the cache."""
    if not hasattr(config, "workerinput"):
        import airdrop.core  # noqa: F401


@pytest.fixture
def shared_data():
    assert SHARED_DATA.is_dir(), f"validation data missing from the repository: {SHARED_DATA}"
    return SHARED_DATA
