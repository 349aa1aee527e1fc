"""The ``montecarlo`` command: dispersions (`dispersion`), the chunked parallel runner (`runner`) and
the landing statistics (`statistics`)."""

from .._callable import make_callable

make_callable(__name__, "airdrop.montecarlo.api:run")  # airdrop.montecarlo(...) is the Python API (airdrop.montecarlo.api.run)
