"""Scenario layer: the file format (`schema`), loading and validation (`loading`), dotted-path
overrides (`overrides`) and the compilation of a validated scenario into the flat arrays the
numerical core reads (`compile`).

A scenario is data: the environment, the vehicle, the release state, the parachutes and the event
sequence. Every numeric value is addressed by a dotted path (``parachutes.main.cd``,
``sequence.test_eject.when.dynamic_pressure_pa``, ``vehicle.inertia_kgm2.1``); list items with a
``name`` are addressed by that name. The same paths name parameters in ``--set``, dispersions and
identification.
"""

from .loading import (
                      default_scenario_path,
                      format_validation_error,
                      load_scenario,
                      located,
                      read_source,
                      read_yaml,
                      scenario_dict,
                      validate_data,
                      with_values,
)
from .overrides import get_path, is_number, parse_overrides, set_path
from .schema import Scenario

__all__ = [
    "Scenario", "default_scenario_path", "format_validation_error", "get_path", "is_number", "load_scenario",
    "located", "parse_overrides", "read_source", "read_yaml", "scenario_dict", "set_path", "validate_data", "with_values",
]
