"""A loaded scenario for the Python API (``airdrop.load``) and the one resolver every job uses.

``airdrop.load(path_or_dict, set={...})`` validates a scenario and keeps what is needed to fly it
again with further overrides: its file (so table files resolve and messages name its lines) or its
mapping, and the ``set`` items. Every job (simulate, montecarlo, identify, diagnose) resolves its
scenario argument with :func:`resolve`, so the CLI (a path) and the API (a loaded scenario, a path
or a mapping) run the same code.
"""

from __future__ import annotations

import copy
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InputError
from .loading import load_scenario, scenario_dict, validate_data
from .overrides import parse_overrides, set_path
from .schema import Scenario


def _plain(obj):
    """numpy scalars and arrays as Python numbers and lists (for json.dumps)."""
    if hasattr(obj, "tolist"):
        return obj.tolist()
    raise TypeError(type(obj).__name__)


def _override_items(values: dict | None) -> list[str]:
    """``{path: value}`` as ``PATH=VALUE`` items, the value written as JSON (which YAML reads back as the
    same Python value: a string stays a string, a dict a mapping)."""
    items = []
    for key, value in (values or {}).items():
        if isinstance(value, float) and not math.isfinite(value):
            raise InputError(f"set: {key}: {value} is not a finite number")
        try:
            items.append(f"{key}={json.dumps(value, default=_plain)}")
        except TypeError:
            raise InputError(f"set: {key}: {value!r} is not a number, string, list or mapping") from None
    return items


@dataclass(frozen=True)
class LoadedScenario:
    """A validated scenario and how to reproduce it.

    Attributes
    ----------
    scenario : Scenario
        The validated scenario (pydantic model; e.g. ``s.scenario.vehicle.mass_kg``).
    base_dir : Path
        Folder that relative table files are resolved against.
    path : Path or None
        The YAML file it came from (None for a mapping).
    data : dict or None
        The mapping it came from, before overrides (None for a file).
    overrides : list of str
        ``PATH=VALUE`` items applied, in order.
    """

    scenario: Scenario
    base_dir: Path
    path: Path | None = None
    data: dict | None = None
    overrides: list[str] = field(default_factory=list)

    @property
    def name(self) -> str:
        return self.scenario.name

    def as_dict(self) -> dict:
        """The scenario as plain data with defaults filled."""
        return scenario_dict(self.scenario)

    def with_set(self, values: dict | None = None, items: list[str] | None = None) -> LoadedScenario:
        """A copy with more overrides: ``values`` as ``{path: value}`` and/or ``items`` as ``PATH=VALUE``."""
        return _load(self.path, self.data, self.base_dir, [*self.overrides, *_override_items(values), *(items or [])])

    def __repr__(self) -> str:
        src = str(self.path) if self.path else "<mapping>"
        return f"LoadedScenario({self.name!r} from {src}, overrides={self.overrides!r})"


def _load(path, data, base_dir, items: list[str]) -> LoadedScenario:
    if data is None:
        scen, base, _ = load_scenario(path, items)
        return LoadedScenario(scen, base, None if path is None else Path(path), None, list(items))
    raw = copy.deepcopy(data)
    for key, value in parse_overrides(items):
        set_path(raw, key, value)
    return LoadedScenario(validate_data(raw, "scenario mapping"), Path(base_dir), None, data, list(items))


def load(source: str | Path | dict | None = None, set: dict[str, Any] | None = None,
         base_dir: str | Path | None = None) -> LoadedScenario:
    """Load and validate a scenario for the Python API.

    Parameters
    ----------
    source : path, dict or None
        A YAML file, a scenario mapping (the YAML's structure as Python data) or None (the packaged
        paper scenario).
    set : dict, optional
        Overrides ``{dotted.path: value}``, as ``--set`` on the command line
        (``{"parachutes.main.cd": 0.7, "release.altitude_m": 3000}``).
    base_dir : path, optional
        Folder for relative table files of a mapping (default: the current folder).

    Returns
    -------
    LoadedScenario

    Raises
    ------
    airdrop.errors.InputError
        The file, a key or a value is invalid (the message names it).
    """
    if isinstance(source, LoadedScenario):
        return source.with_set(set) if set else source
    if isinstance(source, Scenario):
        source = scenario_dict(source)
    if isinstance(source, dict):
        return _load(None, source, Path(base_dir) if base_dir else Path.cwd(), _override_items(set))
    return _load(source, None, None, _override_items(set))


def resolve(scenario, overrides: list[str] | None = None) -> tuple[Scenario, Path, dict]:
    """``(scenario, base_dir, raw)`` of a job's scenario argument: a path or None (as
    :func:`~airdrop.scenario.loading.load_scenario`), a :class:`LoadedScenario`, a mapping or a
    :class:`Scenario`, with ``overrides`` (``PATH=VALUE``) applied."""
    if scenario is None or isinstance(scenario, (str, Path)):
        return load_scenario(scenario, overrides)
    s = load(scenario)
    if overrides:
        s = s.with_set(items=list(overrides))
    return s.scenario, s.base_dir, scenario_dict(s.scenario)
