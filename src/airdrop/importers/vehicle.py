"""What a rocket log does not say: the vehicle description (``--vehicle FILE`` and ``--set``).

A flight log records the flight, not the vehicle: mass, inertia, parachute sizes, the altimeter's
deploy setting and (for a log of heights above the pad) the pad's elevation come from the user.
The description is a small YAML file (safe-loaded), every key optional::

    name: Genesis (Faraday Rocketry UPV, EuRoC 2023)
    source: [where each number comes from, one line each]
    mass_kg: 9.214                  # in descent
    inertia_kgm2: [0.0102, 5.19, 5.19]
    reference_area_m2: 0.00694      # body cross-section
    cd: 0.0                         # body drag (0: the parachutes carry all the drag)
    ground_altitude_m: 160          # pad elevation, m MSL
    drogue: {cd: 1.5, area_m2: 0.19}                       # or diameter_m, or cds_m2 with cd
    main: {cd: 1.5, area_m2: 0.7333, deploy_agl_m: 870}    # the altimeter's (barometric) setting
                                    # offset_m: canopy behind the centre of mass, m (default 0.5, placeholder)

``import --set KEY=VALUE`` sets or overrides one key of it (dotted for the parachutes:
``main.deploy_agl_m=457``). Whatever stays unknown is written into the scenario as a value
listed under its top-level ``placeholders:`` key, which ``airdrop validate`` reports.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ..errors import InputError

Pos = Annotated[float, Field(gt=0, allow_inf_nan=False)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Chute(_Strict):
    """One parachute: drag coefficient and size (area, nominal diameter, or Cd*S with cd)."""

    cd: Pos | None = None
    area_m2: Pos | None = None
    diameter_m: Pos | None = None
    cds_m2: Pos | None = None
    deploy_agl_m: float | None = None
    offset_m: Pos | None = None  # canopy's centre of pressure behind the payload's centre of mass, m

    @model_validator(mode="after")
    def _size(self):
        sizes = [k for k in ("area_m2", "diameter_m", "cds_m2") if getattr(self, k) is not None]
        if len(sizes) > 1:
            raise ValueError(f"give one of area_m2, diameter_m, cds_m2 (got {', '.join(sizes)})")
        if self.cds_m2 is not None and self.cd is None:
            raise ValueError("cds_m2 needs cd too (the split of Cd*S into cd and area sets the canopy's apparent mass)")
        return self

    def cd_area(self) -> tuple[float, float] | None:
        """(cd, area_m2) when both are known, else None."""
        if self.cd is None:
            return None
        if self.area_m2 is not None:
            return self.cd, self.area_m2
        if self.diameter_m is not None:
            return self.cd, math.pi * self.diameter_m ** 2 / 4.0
        if self.cds_m2 is not None:
            return self.cd, self.cds_m2 / self.cd
        return None


class VehicleSpec(_Strict):
    """The vehicle description; every field optional (unknown = placeholder in the scenario)."""

    name: str | None = None
    source: list[str] | str | None = None
    mass_kg: Pos | None = None
    inertia_kgm2: Annotated[list[Pos], Field(min_length=3, max_length=3)] | None = None
    reference_area_m2: Pos | None = None
    cd: Annotated[float, Field(ge=0, allow_inf_nan=False)] | None = None
    ground_altitude_m: float | None = None
    drogue: Chute | None = None
    main: Chute | None = None

    def source_lines(self) -> list[str]:
        s = self.source or []
        return [ln for part in ([s] if isinstance(s, str) else s) for ln in str(part).splitlines()]


def _set(data: dict, key: str, value: Any) -> None:
    parts = key.split(".")
    node = data
    for part in parts[:-1]:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise InputError(f"import --set {key}: '{part}' is a value, not a section")
    node[parts[-1]] = value


def load_vehicle(path: Path | None = None, sets: list[tuple[str, Any]] | None = None) -> VehicleSpec:
    """Read a vehicle description and apply ``--set`` pairs; InputError naming the file and key."""
    data: dict = {}
    where = "import --set"
    if path is not None:
        path = Path(path)
        if not path.is_file():
            raise InputError(f"--vehicle {path}: file not found (a YAML vehicle description)")
        try:
            data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            at = f" line {mark.line + 1}" if mark is not None else ""
            raise InputError(f"--vehicle {path}:{at}: not valid YAML") from None
        if not isinstance(data, dict):
            raise InputError(f"--vehicle {path}: expected a mapping of keys (mass_kg, drogue, main, ...)")
        where = f"--vehicle {path}"
    for key, value in sets or []:
        _set(data, key, value)
    try:
        return VehicleSpec.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(x) for x in err["loc"]) or "(top)"
        allowed = ", ".join(VehicleSpec.model_fields)
        raise InputError(f"{where}: {loc}: {err['msg']} (vehicle keys: {allowed}; parachutes drogue/main: "
                         f"{', '.join(Chute.model_fields)})") from None
