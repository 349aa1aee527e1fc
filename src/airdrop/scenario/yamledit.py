"""Comment-preserving YAML edits: change values in a user's file by replacing only their text spans.

:func:`update_yaml_text` takes the text of a YAML file and ``{path: value}`` changes and returns the
text with each value's span (from the composed node's marks) replaced by the value's YAML, so
comments, key order, quoting and layout elsewhere survive. A path the file does not hold is
inserted into its deepest existing mapping (after that mapping's last entry, at its indentation) or
appended to its list. The result is parsed back and checked against the intended values.

:func:`rewrite_scenario` writes a scenario that a command has changed (``diagnose``'s extended
model) back into the user's file: it diffs the new mapping against the validated scenario and
edits only what differs, plus the values ``--set`` gave.
"""

from __future__ import annotations

import json
import math
from typing import Any

import yaml

from .yaml12 import Loader, Source, dumps, split_dotted

FLOW_WIDTH = 100  # a collection replacing a plain value stays on its line up to this width


# ----------------------------------------------------------------------------- rendering
def _inline(value: Any, flow: bool) -> str:
    """One-line YAML of ``value`` (flow style for collections); safe inside a flow collection when ``flow``."""
    if isinstance(value, str) and ("\n" in value or (flow and any(c in value for c in ",[]{}#"))):
        return json.dumps(value, ensure_ascii=False)  # a JSON string is a YAML double-quoted scalar
    text = dumps(value, default_flow_style=True, width=10**9).rstrip("\n")
    if text.endswith("\n..."):
        text = text[:-4].rstrip("\n")
    return text


def _block(value: Any, indent: int) -> str:
    """Block YAML of a collection, every line but the first indented by ``indent`` spaces."""
    lines = dumps(value, default_flow_style=None, width=100).rstrip("\n").split("\n")
    return "\n".join([lines[0]] + [" " * indent + ln for ln in lines[1:]])


def _after_key(value: Any, indent: int, width_left: int) -> str:
    """The text after ``key:`` for ``value`` in block context (leading space or newline included)."""
    if isinstance(value, (dict, list)) and value:
        flow = _inline(value, True)
        if len(flow) <= width_left:
            return " " + flow
        return "\n" + " " * indent + _block(value, indent)
    return " " + _inline(value, False)


def _key(key: str) -> str:
    return _inline(str(key), True)


# ----------------------------------------------------------------------------- node helpers
def _compose(text: str):
    loader = Loader(text)
    try:
        return loader.get_single_node()
    finally:
        loader.dispose()


def _content_end(node) -> int:
    """Index just after the last character of ``node``'s own content (trailing comments excluded)."""
    if isinstance(node, yaml.ScalarNode) or node.flow_style or not node.value:
        return node.end_mark.index
    last = node.value[-1]
    return _content_end(last[1] if isinstance(node, yaml.MappingNode) else last)


def _line_end(text: str, index: int) -> int:
    """Index just after the newline that ends the line holding ``index`` (len(text) at the end)."""
    nl = text.find("\n", index)
    return len(text) if nl < 0 else nl + 1


def _line_start(text: str, index: int) -> int:
    return text.rfind("\n", 0, index) + 1


def _in_flow(chain) -> bool:
    return any(getattr(v, "flow_style", False) for _, v in chain[:-1])


def _splice(text: str, start: int, end: int, new: str) -> str:
    if start > 0 and text[start - 1] == ":" and new and new[0] not in " \n":
        new = " " + new  # an empty value right after "key:"
    gap = len(text[end:]) - len(text[end:].lstrip(" "))
    if "\n" not in new and "\n" not in text[start:end] and text[end + gap:end + gap + 1] == "#":
        # keep a trailing comment in its column where the new value leaves room
        end, new = end + gap, new + " " * max(1, gap - (len(new) - (end - start)))
    return text[:start] + new + text[end:]


def _replace(text: str, chain, value) -> str:
    """Replace the value node at the end of ``chain`` by ``value``."""
    key, node = chain[-1]
    flow = _in_flow(chain)
    start, end = node.start_mark.index, _content_end(node)
    if flow or isinstance(node, yaml.ScalarNode) or node.flow_style:
        if isinstance(value, (dict, list)) and value and not flow:
            col = key.start_mark.column if key is not node else node.start_mark.column
            left = 120 - (start - _line_start(text, start))
            new = _after_key(value, col + 2, left)
            if new.startswith("\n"):  # a block: the span starts after "key:", not after "key: "
                while start > 0 and text[start - 1] == " ":
                    start -= 1
                return _splice(text, start, end, new)
            return _splice(text, start, end, new[1:])
        return _splice(text, start, end, _inline(value, flow))
    if isinstance(value, (dict, list)) and value:
        return _splice(text, start, end, _block(value, node.start_mark.column))
    return _splice(text, start, end, _inline(value, False))


def _nest(parts: list, value):
    for part in reversed(parts):
        value = {part: value}
    return value


def _insert(text: str, chain, node, rest: list, value) -> str:
    """Insert ``rest`` (parts the file lacks) with ``value`` under ``node`` (the deepest existing one)."""
    if isinstance(node, yaml.ScalarNode):
        if node.tag != "tag:yaml.org,2002:null":
            raise ValueError(f"cannot put '{rest[0]}' under the value {node.value!r}")
        return _replace(text, chain, _nest(rest, value)) if chain else dumps(_nest(rest, value))
    if isinstance(node, yaml.SequenceNode):
        head = rest[0]
        item = value if len(rest) == 1 and not isinstance(head, str) else None
        if item is None:
            item = {"name": head, **(_nest(rest[1:], value) if len(rest) > 1 else value)} \
                if isinstance(head, str) else _nest(rest[1:], value)
        return _append_item(text, chain, node, item)
    if any(isinstance(r, int) or str(r).lstrip("-").isdigit() for r in rest):
        raise ValueError(f"cannot create list item {'.'.join(map(str, rest))} under a key the file lacks; give the whole list")
    head, sub = str(rest[0]), (_nest(rest[1:], value) if len(rest) > 1 else value)
    if node.flow_style or _in_flow(chain + [(None, node)]):
        pos, sep = _flow_end(text, node)
        return _splice(text, pos, pos, f"{sep}{_key(head)}: {_inline(sub, True)}")
    indent = node.value[0][0].start_mark.column if node.value else node.start_mark.column
    pos = _line_end(text, _content_end(node))
    prefix = "" if pos == 0 or text[pos - 1] == "\n" else "\n"
    line = f"{' ' * indent}{_key(head)}:{_after_key(sub, indent + 2, 120 - indent - len(head) - 2)}\n"
    return _splice(text, pos, pos, prefix + line)


def _flow_end(text: str, node) -> tuple[int, str]:
    """Where a new entry goes in a flow collection (before its closing bracket, after the last entry) and
    the separator it needs."""
    pos = node.end_mark.index - 1
    while pos > 0 and text[pos - 1] in " \t\n":
        pos -= 1
    return pos, (", " if node.value else "")


def _append_item(text: str, chain, node, item) -> str:
    if node.flow_style or not node.value:
        pos, sep = _flow_end(text, node)
        return _splice(text, pos, pos, f"{sep}{_inline(item, True)}")
    first = node.value[0].start_mark.index
    dash = text.rfind("-", 0, first)
    col = dash - _line_start(text, dash)
    pos = _line_end(text, _content_end(node))
    prefix = "" if text[pos - 1] == "\n" else "\n"
    body = _block(item, col + 2) if isinstance(item, (dict, list)) and item else _inline(item, False)
    return _splice(text, pos, pos, f"{prefix}{' ' * col}- {body}\n")


# ----------------------------------------------------------------------------- public
def _parts(path) -> list:
    return list(path) if isinstance(path, (tuple, list)) else split_dotted(str(path))


def lookup(data, parts) -> tuple[bool, Any]:
    """(found, value) at ``parts`` in plain data: mapping keys (greedy over dotted keys), list items by
    index or by ``name``."""
    parts = list(parts)
    i, node = 0, data
    while i < len(parts):
        if isinstance(node, dict):
            ends = range(len(parts), i, -1) if all(isinstance(p, str) for p in parts[i:]) else [i + 1]
            for j in ends:
                key = ".".join(parts[i:j]) if j > i + 1 else parts[i]
                if key in node:
                    node, i = node[key], j
                    break
            else:
                return False, None
        elif isinstance(node, list):
            part = parts[i]
            names = [it.get("name") if isinstance(it, dict) else None for it in node]
            if part in names:
                node = node[names.index(part)]
            elif isinstance(part, int) or str(part).lstrip("-").isdigit():
                k = int(part)
                if not -len(node) <= k < len(node):
                    return False, None
                node = node[k]
            else:
                return False, None
            i += 1
        else:
            return False, None
    return True, node


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b
    return a == b


def update_yaml_text(text: str, changes: dict) -> str:
    """Set values in YAML text, keeping its comments and layout.

    Parameters
    ----------
    text : str
        A YAML document whose root is a mapping (or empty).
    changes : dict
        ``{path: value}``; a path is dotted (``parachutes.main.cd``; list items by ``name`` or index;
        keys that contain dots, such as dispersion paths, are matched greedily) or a tuple of parts.
        A value may be a scalar, a list or a mapping (replacing the whole node).

    Returns
    -------
    str
        The edited text; re-parsed, it holds every changed value and is otherwise unchanged.

    Raises
    ------
    ValueError
        When a path runs through a value that is not a mapping or list, or the edit would not read back.
    """
    for path, value in changes.items():
        parts = _parts(path)
        root = _compose(text)
        if root is None:
            text = (text + ("\n" if text and not text.endswith("\n") else "")) + dumps(_nest(parts, value))
            continue
        src = Source("", text, root)
        chain, used = src.walk(parts)
        if used == len(parts) and chain:
            text = _replace(text, chain, value)
        else:
            node = chain[-1][1] if chain else root
            text = _insert(text, chain, node, parts[used:], value)
    data = yaml.load(text, Loader=Loader)  # noqa: S506 - a SafeLoader subclass
    paths = [_parts(p) for p in changes]
    for k, (path, value) in enumerate(changes.items()):
        if any(later == paths[k][:len(later)] for later in paths[k + 1:]):
            continue  # replaced by a later change
        found, got = lookup(data, paths[k])
        if found and isinstance(got, dict) and isinstance(value, dict) and "name" in got and "name" not in value:
            got = {k: v for k, v in got.items() if k != "name"}  # a list item appended by its name
        if not found or not _same(got, value):
            raise ValueError(f"editing {path} did not read back (got {got!r}, wanted {value!r})")
    return text


def diff_paths(old, new, path: tuple = ()) -> list[tuple[tuple, Any]]:
    """The (path, new value) pairs where ``new`` differs from ``old``; a mapping whose ``model`` changed,
    or a list whose items do not match by name, is one change."""
    if isinstance(old, dict) and isinstance(new, dict) and old.get("model") == new.get("model"):
        out = []
        for k, v in new.items():
            if k not in old:
                out.append((path + (k,), v))
            elif not _same(old[k], v):
                out += diff_paths(old[k], v, path + (k,))
        out += [(path + (k,), None) for k in old if k not in new]
        return out
    if isinstance(old, list) and isinstance(new, list) and len(old) == len(new) and old and \
            all(isinstance(a, dict) and isinstance(b, dict) and a.get("name") == b.get("name") for a, b in zip(old, new)):
        out = []
        for i, (a, b) in enumerate(zip(old, new)):
            out += diff_paths(a, b, path + (a["name"] if isinstance(a.get("name"), str) else i,))
        return out
    return [] if _same(old, new) else [(path, new)]


def rewrite_scenario(scen, new_raw: dict, header: str = "") -> str:
    """The YAML text of ``new_raw`` written into the user's scenario file with only the changed values
    edited (comments and layout survive); a plain dump when ``scen`` was not loaded from a file.

    Parameters
    ----------
    scen : airdrop.scenario.Scenario
        The validated scenario (as loaded: ``scen._source`` holds the file's text and ``--set`` paths).
    new_raw : dict
        The changed scenario as plain data (e.g. ``scenario_dict(scen)`` with edits).
    header : str
        Comment lines to put on top (each starting with ``#``).
    """
    from .loading import scenario_dict

    src = getattr(scen, "_source", None)
    if src is None or src.tree() is None:
        return header + dumps(new_raw)
    changes = dict(diff_paths(scenario_dict(scen), new_raw))
    for ov in src.overrides:  # values --set gave are not in the file yet
        found, value = lookup(new_raw, split_dotted(ov))
        if found and not any(tuple(split_dotted(ov))[:len(p)] == p for p in changes):
            changes[ov] = value
    return header + update_yaml_text(src.text, changes)
