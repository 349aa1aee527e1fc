"""The result of a job run from Python: its summary dict, its tables (pandas DataFrames) and where
its files went (if anywhere)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


@dataclass
class Result:
    """What ``airdrop.simulate``, ``airdrop.montecarlo``, ``airdrop.identify`` and ``airdrop.diagnose`` return.

    Attributes
    ----------
    kind : str
        ``simulate``, ``montecarlo``, ``identify`` or ``diagnose``.
    summary : dict
        The summary the command writes as JSON (summary.json, identified.json, diagnosis.json).
    tables : dict of str to pandas.DataFrame
        The command's tables (``trajectory``, ``samples``, ``fit``, ``residuals``); each is also an
        attribute (``result.trajectory``).
    out : Path or None
        The folder the files were written to (None: nothing was written).
    extra : dict
        Other products (``extended_scenario``, ``report``).
    """

    kind: str
    summary: dict
    tables: dict[str, Any] = field(default_factory=dict)
    out: Path | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def __getattr__(self, name: str):
        tables = self.__dict__.get("tables", {})
        extra = self.__dict__.get("extra", {})
        if name in tables:
            return tables[name]
        if name in extra:
            return extra[name]
        raise AttributeError(f"{type(self).__name__} of {self.__dict__.get('kind')!r} has no {name!r} "
                             f"(tables: {', '.join(tables) or 'none'})")

    def __getitem__(self, key: str):
        """``result["cep_m"]``: a summary entry."""
        return self.summary[key]

    def __repr__(self) -> str:
        shapes = ", ".join(f"{k}: {v.shape[0]} x {v.shape[1]}" for k, v in self.tables.items())
        return f"Result({self.kind}, tables [{shapes}], out={self.out})"
