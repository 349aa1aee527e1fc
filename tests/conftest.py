"""Shared test helpers: scenario builders and a CLI runner (a real subprocess, as users run it)."""

from __future__ import annotations

import copy
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT / "validation" / "data"  # the real records, in the repository (see its README)

# The reference drop: 100 kg under one 25 m2 main, vertical release at 3 km.
REFERENCE_DROP = {
    "name": "reference-drop",
    "environment": {"ground_altitude_m": 0, "atmosphere": {"model": "us76", "temperature_offset_k": 0}, "wind": {"model": "none"}},
    "vehicle": {"mass_kg": 100, "inertia_kgm2": [10, 20, 20], "reference_area_m2": 0.01, "cd": 0.0},
    "release": {"altitude_m": 3000, "speed_mps": 10, "flight_path_deg": -90, "heading_deg": 0},
    "parachutes": [{"name": "main", "cd": 0.8, "area_m2": 25, "offset_m": 5, "inflation": {"model": "instant"},
                    "unloading": {"initial_ratio": 1.0, "recovery_time_s": 1.0}, "apparent_mass": {"model": "canopy"}}],
    "sequence": [{"name": "open", "when": {"time_s": 0}, "deploy": ["main"]}],
}


def reference_drop(**changes) -> dict:
    """A deep copy of the reference drop with dotted-path changes applied."""
    from airdrop.scenario import set_path

    data = copy.deepcopy(REFERENCE_DROP)
    for key, value in changes.items():
        set_path(data, key.replace("__", "."), value)
    return data


def write_yaml(path: Path, data: dict) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def run_cli(*args, cwd=None, timeout=300):
    """Run `python -m airdrop ARGS` and return the CompletedProcess (text)."""
    env = dict(os.environ)
    env.pop("AIRDROP_DEBUG", None)
    return subprocess.run([sys.executable, "-m", "airdrop", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout, env=env)


@pytest.fixture
def shared_data():
    assert SHARED_DATA.is_dir(), f"validation data missing from the repository: {SHARED_DATA}"
    return SHARED_DATA
