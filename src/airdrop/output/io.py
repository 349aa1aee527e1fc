"""Atomic output writing: a result file is either absent or complete, never half-written.

Each writer writes to a temporary file in the destination folder and renames it into place
(`os.replace` is atomic on POSIX within one file system).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

from ..errors import InputError


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file + rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write text (UTF-8) atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def _json_default(obj: Any) -> Any:
    import numpy as np

    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.bool_):
        return bool(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def _clean_nan(obj: Any) -> Any:
    """Replace non-finite floats by None so the JSON is strict (RFC 8259)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _clean_nan(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean_nan(v) for v in obj]
    return obj


def write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Write strict JSON (NaN -> null) atomically."""
    text = json.dumps(_clean_nan(json.loads(json.dumps(obj, default=_json_default))), indent=2)
    return atomic_write_text(path, text + "\n")


def write_parquet(path: str | os.PathLike, df) -> Path:
    """Write a pandas DataFrame to Parquet atomically."""
    import io as _io

    buf = _io.BytesIO()
    df.to_parquet(buf, index=False)
    return atomic_write_bytes(path, buf.getvalue())


def write_csv(path: str | os.PathLike, df) -> Path:
    """Write a pandas DataFrame to CSV atomically."""
    return atomic_write_text(path, df.to_csv(index=False))


def prepare_out_dir(out: str | os.PathLike, products: list[str], overwrite: bool) -> Path:
    """Create ``out`` if needed; refuse if it already holds any of ``products`` unless overwrite.

    Raises
    ------
    InputError
        When the folder holds results and ``overwrite`` is false, or the path is a file.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a folder")
    if out.is_dir() and not overwrite:
        present = [p for p in products if (out / p).exists()]
        if present:
            raise InputError(
                f"--out {out}: already holds results ({', '.join(present)}); "
                "choose another folder or pass --overwrite"
            )
    out.mkdir(parents=True, exist_ok=True)
    return out


def read_table(path: str | os.PathLike):
    """Read a CSV or Parquet table into a DataFrame, with a clear error for a bad file."""
    import pandas as pd

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: file not found")
    try:
        if path.suffix.lower() in (".parquet", ".pq"):
            return pd.read_parquet(path)
        return pd.read_csv(path, comment="#")
    except Exception as exc:  # noqa: BLE001  pandas raises many types for bad files
        raise InputError(f"{path}: cannot read as a table ({exc.__class__.__name__}: {str(exc)[:200]})") from None
