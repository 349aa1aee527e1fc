"""The ``identify`` command: measured data and fit options (`data`), the identification problem and
job (`problem`), and the optimisers with their uncertainty estimates (`optimisers`)."""
