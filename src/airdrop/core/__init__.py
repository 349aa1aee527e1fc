"""The compiled numerical core: small pure functions on plain arrays and floats (numba, cache=True).

Nothing in this package imports pydantic or pandas. Kernels use numba's ``error_model="numpy"``:
a division by zero in a rejected trial step gives inf/NaN, which the integrator rejects or reports
as a diverged flight, instead of raising out of a whole batch. The layer above (`airdrop.scenario.compile`) turns a
validated scenario into the flat arrays these functions take; `layout` fixes where each value sits.

Numba's on-disk cache is keyed on each function's own source file, so a kernel compiled against an
older version of another core module (a layout constant, a callee) would be reused. On import we
hash all core sources and drop the cache when any of them changed.
"""

import hashlib
from pathlib import Path


def _invalidate_stale_cache() -> None:
    here = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for src in sorted(here.glob("*.py")):
        digest.update(src.name.encode())
        digest.update(src.read_bytes())
    cache = here / "__pycache__"
    stamp = cache / "airdrop_core_sources.sha256"
    want = digest.hexdigest()
    try:
        if stamp.is_file() and stamp.read_text() == want:
            return
        cache.mkdir(exist_ok=True)
        for f in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")):
            f.unlink(missing_ok=True)
        stamp.write_text(want)
    except OSError:  # read-only install: numba falls back to its own cache location rules
        pass


_invalidate_stale_cache()
