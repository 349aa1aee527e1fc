"""Loading a scenario: YAML (safe loader only), ``--set`` overrides, validation with messages that name the key."""

from __future__ import annotations

import copy
import difflib
import types
import typing
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Union

import yaml
from pydantic import BaseModel, ValidationError

from ..errors import InputError
from .overrides import parse_overrides, set_path
from .schema import Scenario


def default_scenario_path() -> Path:
    """The packaged default scenario (the paper's airdrop)."""
    return Path(str(resources.files("airdrop").joinpath("data/paper_airdrop.yaml")))


def read_yaml(path: str | Path) -> dict:
    """Read a YAML mapping with ``yaml.safe_load``; syntax errors name the line."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: file not found")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read ({exc})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.constructor.ConstructorError as exc:
        mark = exc.problem_mark
        where = f" (line {mark.line + 1})" if mark else ""
        raise InputError(f"{path}{where}: YAML tag not allowed: {exc.problem}; scenarios are plain data") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "somewhere"
        problem = getattr(exc, "problem", None) or str(exc)
        raise InputError(f"{path}: YAML syntax error at {where}: {problem}") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: the scenario must be a YAML mapping (key: value), got {type(data).__name__}")
    return data


def _field_names(model) -> list[str]:
    return list(model.model_fields) if isinstance(model, type) and issubclass(model, BaseModel) else []


def _submodel(model, key):
    """The pydantic model found at ``key`` under ``model`` (through lists, optionals, unions)."""
    if not (isinstance(model, type) and issubclass(model, BaseModel)) or key not in model.model_fields:
        return None
    ann = model.model_fields[key].annotation
    return ann


def _unwrap(ann, key=None):

    origin = typing.get_origin(ann)
    if origin is Annotated:
        return _unwrap(typing.get_args(ann)[0], key)
    if origin in (Union, types.UnionType):
        models = [a for a in typing.get_args(ann) if a is not type(None)]
        for m in models:
            m = _unwrap(m)
            if isinstance(m, type) and issubclass(m, BaseModel) and "model" in m.model_fields:
                lit = typing.get_args(m.model_fields["model"].annotation)
                if key is not None and key in lit:
                    return m
        return _unwrap(models[0]) if len(models) == 1 else models
    if origin in (list, dict):
        return ann
    return ann


def _allowed_keys(loc: tuple) -> list[str]:

    cur: Any = Scenario
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        if isinstance(cur, list):  # union: the part is the discriminator tag
            picked = [m for m in cur if isinstance(m, type) and "model" in m.model_fields and part in typing.get_args(m.model_fields["model"].annotation)]
            if picked:
                cur = picked[0]
                continue
            return []
        ann = _submodel(cur, part)
        if ann is None:
            return []
        ann = _unwrap(ann)
        while typing.get_origin(ann) in (list,):
            ann = _unwrap(typing.get_args(ann)[0])
        cur = ann
    if isinstance(cur, list):
        keys = set()
        for m in cur:
            keys.update(_field_names(m))
        return sorted(keys)
    return _field_names(cur)


def _loc_text(loc, data) -> str:
    """Dotted location; list indices replaced by the item's name where it has one."""
    parts = []
    node = data
    for part in loc:
        if isinstance(part, int) and isinstance(node, list) and part < len(node):
            item = node[part]
            parts.append(str(item.get("name", part)) if isinstance(item, dict) else str(part))
            node = item
        else:
            parts.append(str(part))
            node = node.get(part) if isinstance(node, dict) else None
    return ".".join(parts)


def format_validation_error(exc: ValidationError, data: dict, source: str) -> str:
    lines = []
    for err in exc.errors()[:8]:
        loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and p in ("function-after", "function-before")))
        # drop discriminator tags from the printed path
        printable = []
        node = data
        for part in loc:
            if isinstance(node, dict) and isinstance(part, str) and part not in node and node.get("model") == part:
                continue
            printable.append(part)
            node = node.get(part) if isinstance(node, dict) else (node[part] if isinstance(node, list) and isinstance(part, int) and part < len(node) else None)
        where = _loc_text(tuple(printable), data) or "(top level)"
        if err["type"] == "extra_forbidden":
            allowed = _allowed_keys(loc)
            hint = difflib.get_close_matches(str(loc[-1]), allowed, n=1, cutoff=0.5)
            msg = "unknown key" + (f"; did you mean '{hint[0]}'?" if hint else "") + (f" (allowed: {', '.join(allowed)})" if allowed else "")
        elif err["type"] == "union_tag_invalid":
            msg = err["msg"]
        else:
            msg = err["msg"]
            if err["type"] not in ("missing",) and "input" in err and not isinstance(err["input"], (dict, list)):
                msg += f" (got {err['input']!r})"
        lines.append(f"{source}: {where}: {msg}")
    if len(exc.errors()) > 8:
        lines.append(f"... and {len(exc.errors()) - 8} more")
    return "\n".join(lines)



def validate_data(data: dict, source: str = "scenario") -> Scenario:
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise InputError(format_validation_error(exc, data, source)) from None


def load_scenario(path: str | Path | None = None, overrides: list[str] | None = None) -> tuple[Scenario, Path, dict]:
    """Load, override and validate a scenario.

    Returns
    -------
    (Scenario, base_dir, raw) : the validated scenario, the folder its table files are relative to,
    and the raw mapping after overrides.
    """
    path = Path(path) if path is not None else default_scenario_path()
    data = read_yaml(path)
    for key, value in parse_overrides(overrides):
        set_path(data, key, value)
    scen = validate_data(data, str(path))
    return scen, path.resolve().parent, data


def scenario_dict(scen: Scenario) -> dict:
    """The scenario as plain data with defaults filled (for path lookups and writing YAML)."""
    return scen.model_dump(mode="json", exclude_none=True)


def with_values(scen: Scenario, values: dict[str, float]) -> Scenario:
    """A copy of ``scen`` with numeric values set at dotted paths (validated again)."""
    data = copy.deepcopy(scenario_dict(scen))
    for k, v in values.items():
        set_path(data, k, float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v)
    return validate_data(data)

