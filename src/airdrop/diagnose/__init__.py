"""The ``diagnose`` command: the catalogue of candidate effects (`effects`) and the greedy,
held-out-scored diagnosis (`diagnosis`)."""

from .._callable import make_callable

make_callable(__name__, "airdrop.diagnose.api:run")  # airdrop.diagnose(...) is the Python API (airdrop.diagnose.api.run)
