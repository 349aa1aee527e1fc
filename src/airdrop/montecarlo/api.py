"""``airdrop.montecarlo(s, n=..., seed=...)``: the Monte Carlo study from Python."""

from __future__ import annotations

import tempfile
from pathlib import Path


def run(scenario=None, *, n: int = 1000, seed: int = 0, set: dict | None = None, out: str | Path | None = None,
        sampler: str = "random", until_cep_ci: float | None = None, total_effects: int | None = None, jobs: int = 1,
        plots: bool = False,
        overwrite: bool = False, resume: bool = False, chunk_size: int | None = None, ejection_event: str | None = None,
        **options):
    """Landing dispersion of a scenario under its ``dispersions:`` (as ``airdrop montecarlo``).

    Parameters
    ----------
    scenario : LoadedScenario, path, dict or None
        What :func:`airdrop.load` takes, or its result.
    n, seed : int
        Samples (the most, with ``until_cep_ci``) and run seed; sample i depends on (seed, i) only.
    set : dict, optional
        More overrides ``{dotted.path: value}``.
    out : path, optional
        Keep the results there (samples.parquet, summary.json, report.md, chunks/; PNGs with
        ``plots``). Without it the chunks are staged in a temporary folder that is deleted before
        returning, so nothing is left on disk.
    sampler, until_cep_ci, total_effects, jobs, plots, overwrite, resume, chunk_size, ejection_event
        As the command's ``--sampler``, ``--until-cep-ci``, ``--total-effects``, ``--jobs``, ``--plots``, ...
    **options
        Passed on to :func:`airdrop.montecarlo.runner.run_montecarlo` (``backend``, ``scheduler``).

    Returns
    -------
    airdrop.Result
        ``summary`` (dict, as summary.json; ``summary["cep_m"]``) and ``samples`` (DataFrame, as samples.parquet).
    """
    import pandas as pd

    from ..errors import InputError
    from ..output.results import Result
    from ..scenario.loaded import load
    from .runner import run_montecarlo

    if plots and out is None:
        raise InputError("montecarlo: plots=True needs out= (a folder for the PNG files)")
    s = load(scenario, set=set)
    kw = dict(n=int(n), seed=int(seed), jobs=jobs, resume=resume, plots=plots, quiet=True, chunk_size=chunk_size,
              overwrite=overwrite, ejection=ejection_event, sampler=sampler, until_cep_ci=until_cep_ci,
              total_effects=total_effects, **options)
    if out is not None:
        summary = run_montecarlo(s, out, **kw)
        return Result("montecarlo", summary, {"samples": pd.read_parquet(Path(out) / "samples.parquet")}, Path(out))
    with tempfile.TemporaryDirectory(prefix="airdrop-mc-") as tmp:
        summary = run_montecarlo(s, Path(tmp) / "mc", **kw)
        samples = pd.read_parquet(Path(tmp) / "mc" / "samples.parquet")
    return Result("montecarlo", summary, {"samples": samples}, None)
