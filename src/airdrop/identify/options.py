"""The inputs of an identification run: ``--param PATH=LO:HI``, ``--window START:END``,
``--sigma CHANNEL=VALUE`` and the scenario's ``identification:`` section (:func:`stages_from_section`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..errors import InputError


def _number(text: str, what: str) -> float:
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise InputError(f"{what}: {text!r} is not a number") from None
    if not math.isfinite(v):
        raise InputError(f"{what}: {text!r} must be finite")
    return v


def check_bounds(path: str, lo: float, hi: float, what: str = "--param") -> tuple[str, float, float]:
    """Validate one parameter's search box (finite, ``lo < hi``)."""
    lo, hi = _number(lo, f"{what} {path}"), _number(hi, f"{what} {path}")
    if not lo < hi:
        raise InputError(f"{what} {path}={lo:g}:{hi:g}: the lower bound must be below the upper bound")
    return path, lo, hi


def parse_param(item: str) -> tuple[str, float, float]:
    """``'PATH=LO:HI'`` -> ``(path, lo, hi)``."""
    if "=" not in item or ":" not in item.split("=", 1)[1]:
        raise InputError(f"--param {item!r}: expected PATH=LO:HI, e.g. parachutes.test.cd=0.5:1.0")
    path, box = item.split("=", 1)
    lo, hi = box.split(":", 1)
    return check_bounds(path.strip(), lo.strip(), hi.strip())


def parse_window(item, what: str = "--window") -> tuple[float, float] | None:
    """``'START:END'`` or ``[start, end]`` (s from release; either side may be empty/None) -> tuple."""
    if item is None:
        return None
    if isinstance(item, str):
        if ":" not in item:
            raise InputError(f"{what} {item!r}: expected START:END in s from release, e.g. 2:4.5")
        parts = item.split(":", 1)
    elif isinstance(item, (list, tuple)) and len(item) == 2:
        parts = list(item)
    else:
        raise InputError(f"{what} {item!r}: expected [start, end] in s from release")
    start = -math.inf if parts[0] in (None, "") else _number(parts[0], what)
    end = math.inf if parts[1] in (None, "") else _number(parts[1], what)
    if not start < end:
        raise InputError(f"{what} {start:g}:{end:g}: the start must be before the end")
    return start, end


def parse_sigma(items) -> dict[str, float]:
    """``['CHANNEL=VALUE', ...]`` or ``{channel: value}`` -> ``{channel: sigma}`` (positive, channel units)."""
    out = {}
    pairs = items.items() if isinstance(items, dict) else []
    if not isinstance(items, dict):
        for item in items or []:
            if "=" not in item:
                raise InputError(f"--sigma {item!r}: expected CHANNEL=VALUE, e.g. force_n=2000")
            pairs.append(tuple(s.strip() for s in item.split("=", 1)))
    for ch, val in pairs:
        v = _number(val, f"sigma of {ch}")
        if v <= 0:
            raise InputError(f"sigma of {ch}: must be positive, got {v:g}")
        out[str(ch)] = v
    return out


GA_KEYS = ("population", "generations", "crossover", "mutation", "bits", "elite")


@dataclass
class StageSpec:
    """One identification stage: search ``params`` [(path, lo, hi)] on ``channels`` in ``window``."""

    name: str
    params: list[tuple[str, float, float]]
    channels: list[str]
    window: tuple[float, float] | None = None
    sigma: dict[str, float] = field(default_factory=dict)
    ga: dict = field(default_factory=dict)


def _ga_options(d, where: str) -> dict:
    if d is None:
        return {}
    if not isinstance(d, dict):
        raise InputError(f"{where}.ga: expected a mapping of {', '.join(GA_KEYS)}")
    bad = [k for k in d if k not in GA_KEYS]
    if bad:
        raise InputError(f"{where}.ga: unknown option(s) {', '.join(bad)} (allowed: {', '.join(GA_KEYS)})")
    return {k: (int(v) if k in ("population", "generations", "bits", "elite") else float(v)) for k, v in d.items()}


STAGE_KEYS = ("name", "params", "channels", "window", "sigma", "ga")


def stages_from_section(section) -> tuple[list[StageSpec], dict]:
    """Parse a scenario's ``identification:`` section.

    Parameters
    ----------
    section : list or dict
        A list of stages; or a mapping with ``stages`` (list) and optional run-wide ``data``
        (file, relative to the scenario), ``seed``, ``ga`` and ``sigma``; or a single stage
        mapping. A stage is ``{name, params: {PATH: [lo, hi]}, channels: [...], window: [start,
        end] (s from release, optional), sigma: {channel: value}, ga: {population, ...}}``.

    Returns
    -------
    stages, settings : list of StageSpec, dict
        The stages in order and the run-wide ``data``, ``seed``, ``ga``, ``sigma`` found.
    """
    settings: dict = {}
    if isinstance(section, dict) and "stages" in section:
        extra = [k for k in section if k not in ("stages", "data", "seed", "ga", "sigma")]
        if extra:
            raise InputError(f"identification: unknown key(s) {', '.join(extra)} (allowed: stages, data, seed, ga, sigma)")
        settings = {"data": section.get("data"), "seed": section.get("seed"),
                    "ga": _ga_options(section.get("ga"), "identification"),
                    "sigma": parse_sigma(section.get("sigma") or {})}
        items = section["stages"]
    else:
        items = [section] if isinstance(section, dict) else section
    if not isinstance(items, list) or not items:
        raise InputError("identification: expected a non-empty list of stages")
    stages = []
    for i, st in enumerate(items):
        where = f"identification stage {i + 1}"
        if not isinstance(st, dict):
            raise InputError(f"{where}: expected a mapping with {', '.join(STAGE_KEYS)}")
        bad = [k for k in st if k not in STAGE_KEYS]
        if bad:
            raise InputError(f"{where}: unknown key(s) {', '.join(bad)} (allowed: {', '.join(STAGE_KEYS)})")
        name = str(st.get("name") or f"stage{i + 1}")
        where = f"identification.{name}"
        params = st.get("params")
        if not isinstance(params, dict) or not params:
            raise InputError(f"{where}.params: expected {{PATH: [lo, hi], ...}}")
        plist = []
        for path, box in params.items():
            if not (isinstance(box, (list, tuple)) and len(box) == 2):
                raise InputError(f"{where}.params.{path}: expected [lo, hi], got {box!r}")
            plist.append(check_bounds(str(path), box[0], box[1], what=f"{where}.params"))
        chans = st.get("channels")
        chans = [chans] if isinstance(chans, str) else chans
        if not isinstance(chans, list) or not chans:
            raise InputError(f"{where}.channels: expected a list of channel names, e.g. [force_n]")
        stages.append(StageSpec(name, plist, [str(c) for c in chans], parse_window(st.get("window"), f"{where}.window"),
                                parse_sigma(st.get("sigma") or {}), _ga_options(st.get("ga"), where)))
    names = [s.name for s in stages]
    if len(set(names)) != len(names):
        raise InputError(f"identification: duplicate stage names {names}")
    return stages, settings
