"""The ``diagnose`` command: the catalogue of candidate effects (`effects`) and the greedy,
held-out-scored diagnosis (`diagnosis`)."""
