"""The ``identify`` command: measured data and fit options (`data`), the identification problem and
job (`problem`), and the optimisers with their uncertainty estimates (`optimisers`)."""

from .._callable import make_callable

make_callable(__name__, "airdrop.identify.api:run")  # airdrop.identify(...) is the Python API (airdrop.identify.api.run)
