"""Loading a scenario: YAML 1.2 (safe loader only), ``--set`` overrides, validation with messages that name the
file, line and column of the offending key as well as its dotted path."""

from __future__ import annotations

import contextlib
import copy
from importlib import resources
from pathlib import Path

from pydantic import ValidationError

from ..errors import InputError
from .overrides import parse_overrides, set_path
from .schema import PathError, Scenario
from .yaml12 import Source, load_source, split_dotted


def default_scenario_path() -> Path:
    """The packaged default scenario (the paper's airdrop)."""
    return Path(str(resources.files("airdrop").joinpath("data/paper_airdrop.yaml")))


def read_source(path: str | Path) -> tuple[dict, Source]:
    """Read a YAML mapping with the YAML 1.2 safe loader and keep its marks.

    Returns
    -------
    (dict, Source) : the plain data and its source (text, node tree) for ``file:line:column`` messages.

    Raises
    ------
    InputError
        A missing or unreadable file, a syntax error, a tag, a duplicate key or a document that is not a
        mapping; the message names the file and, where there is one, the line and column.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: file not found")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read ({exc})") from None
    data, src = load_source(text, str(path))
    if not isinstance(data, dict):
        raise InputError(f"{path}: the scenario must be a YAML mapping (key: value), got {type(data).__name__}")
    return data, src


def read_yaml(path: str | Path) -> dict:
    """Read a YAML mapping (YAML 1.2 core schema, safe loader); errors name the file, line and column."""
    return read_source(path)[0]


def _printable_loc(loc: tuple, data) -> tuple:
    """The error location without pydantic's union tags (``'(distribution)'``, a discriminator value)."""
    out = []
    node = data
    for part in loc:
        if isinstance(part, str) and (part.startswith("(") or part in ("function-after", "function-before", "function-wrap")):
            continue
        if isinstance(part, str) and isinstance(node, dict) and part not in node and node.get("model") == part:
            continue  # the tag of a union discriminated by ``model``
        if isinstance(part, str) and isinstance(node, list):
            continue
        out.append(part)
        if isinstance(node, dict):
            node = node.get(part)
        elif isinstance(node, list) and isinstance(part, int) and -len(node) <= part < len(node):
            node = node[part]
        else:
            node = None
    return tuple(out)


def _loc_text(loc, data) -> str:
    """Dotted location; list indices replaced by the item's name where it has one."""
    parts = []
    node = data
    for part in loc:
        if isinstance(part, int) and isinstance(node, list) and -len(node) <= part < len(node):
            item = node[part]
            parts.append(str(item.get("name", part)) if isinstance(item, dict) else str(part))
            node = item
        else:
            parts.append(str(part))
            node = node.get(part) if isinstance(node, dict) else None
    return ".".join(parts)


def _message(err: dict) -> tuple[tuple, str]:
    """(extra location, message) of one pydantic error."""
    exc = (err.get("ctx") or {}).get("error")
    if isinstance(exc, PathError):
        return exc.loc, exc.message
    msg = err["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    if err["type"] == "union_tag_invalid":
        return ("model",), msg
    if err["type"] == "union_tag_not_found":
        disc = (err.get("ctx") or {}).get("discriminator", "'model'")
        return (), f"the {disc} key is missing: it says which kind this is (see `airdrop schema`)"
    if err["type"] not in ("missing",) and "input" in err and not isinstance(err["input"], (dict, list)):
        msg += f" (got {err['input']!r})"
    return (), msg


def where_is(source: Source | None, loc: tuple, dotted: str, fallback: str) -> str:
    """The message prefix of an error at ``loc``: ``file:line:column`` of its key, ``--set PATH`` when
    an override put the value there, or ``fallback``."""
    if source is None:
        return fallback
    ov = source.override_for(dotted)
    if ov is not None:
        return f"{source.file}: --set {ov}"
    return source.locate(loc) or fallback


def format_validation_error(exc: ValidationError, data: dict, source: str, marks: Source | None = None) -> str:
    """One line per error: ``FILE:LINE:COLUMN: dotted.path: what is wrong (and what is allowed)``."""
    lines = []
    errors = exc.errors()
    for err in errors[:8]:
        extra, msg = _message(err)
        loc = _printable_loc(tuple(err["loc"]), data) + extra
        where = _loc_text(loc, data) or "(top level)"
        prefix = where_is(marks, loc, where, source)
        lines.append(f"{prefix}: {msg}" if prefix.endswith(f"--set {where}") else f"{prefix}: {where}: {msg}")
    if len(errors) > 8:
        lines.append(f"... and {len(errors) - 8} more")
    return "\n".join(lines)


def validate_data(data: dict, source: str = "scenario", marks: Source | None = None) -> Scenario:
    """Validate a raw scenario mapping; an InputError names each bad key (with its line when ``marks``)."""
    try:
        scen = Scenario.model_validate(data)
    except ValidationError as exc:
        raise InputError(format_validation_error(exc, data, source, marks)) from None
    scen._source = marks
    return scen


def load_scenario(path: str | Path | None = None, overrides: list[str] | None = None) -> tuple[Scenario, Path, dict]:
    """Load, override and validate a scenario.

    Returns
    -------
    (Scenario, base_dir, raw) : the validated scenario, the folder its table files are relative to,
    and the raw mapping after overrides. The scenario keeps its :class:`~airdrop.scenario.yaml12.Source`
    (``scen._source``) for messages that name a line and for comment-preserving writes.
    """
    path = Path(path) if path is not None else default_scenario_path()
    data, src = read_source(path)
    items = parse_overrides(overrides)
    for key, value in items:
        try:
            set_path(data, key, value)
        except InputError as exc:
            parts = split_dotted(key)
            _, used = src.walk(parts)
            at = src.locate(parts)
            raise InputError(f"{exc} [{'.'.join(parts[:used])} is at {at}]" if at else str(exc)) from None
    src.overrides = [k for k, _ in items]
    scen = validate_data(data, str(path), src)
    return scen, path.resolve().parent, data


@contextlib.contextmanager
def located(scen: Scenario):
    """Re-raise an InputError whose message starts with a scenario path (``dispersions.X.normal: ...``)
    with the file, line and column of that path in front (when the scenario came from a file)."""
    try:
        yield
    except InputError as exc:
        src = getattr(scen, "_source", None)
        text = str(exc)
        head = text.split(": ", 1)[0].split(" ", 1)[0]  # 'identification.s1.params parachutes.x=1:0' -> the path
        if src is None or ":" in head or head.startswith("-"):
            raise
        where = where_is(src, tuple(split_dotted(head)), head, "")
        if not where:
            raise
        raise InputError(f"{where}: {text}") from None


def scenario_dict(scen: Scenario) -> dict:
    """The scenario as plain data with defaults filled (for path lookups and writing YAML)."""
    return scen.model_dump(mode="json", exclude_none=True)


def with_values(scen: Scenario, values: dict[str, float]) -> Scenario:
    """A copy of ``scen`` with numeric values set at dotted paths (validated again)."""
    data = copy.deepcopy(scenario_dict(scen))
    for k, v in values.items():
        set_path(data, k, float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v)
    return validate_data(data)

