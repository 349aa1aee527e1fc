"""The ``montecarlo`` command: dispersions (`dispersion`), the chunked parallel runner (`runner`) and
the landing statistics (`statistics`)."""
