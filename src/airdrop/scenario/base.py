"""The base of the scenario models: strict mappings whose errors carry the path of the offending key."""

from __future__ import annotations

import difflib
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, model_validator

PositiveFloat = Annotated[float, Field(gt=0)]
NonNegFloat = Annotated[float, Field(ge=0)]


class PathError(ValueError):
    """A validation error about a key below the model that raises it: ``loc`` is its path there
    (keys and list indices), ``message`` says what is wrong and what is allowed. The loader adds the
    file, line and column of that key."""

    def __init__(self, loc: tuple, message: str):
        super().__init__(message)
        self.loc = tuple(loc)
        self.message = message


def unknown_key_message(key, allowed) -> str:
    """'unknown key; did you mean ...? (allowed: ...)' for a key not among ``allowed``."""
    allowed = list(allowed)
    hint = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.5)
    return "unknown key" + (f"; did you mean '{hint[0]}'?" if hint else "") + (f" (allowed: {', '.join(allowed)})" if allowed else "")


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, validate_default=True)

    @model_validator(mode="before")
    @classmethod
    def _known_keys(cls, data):
        # extra="forbid" alone reports 'Extra inputs are not permitted'; this names the allowed keys
        if isinstance(data, dict):
            for key in data:
                if key not in cls.model_fields:
                    raise PathError((str(key),), unknown_key_message(key, cls.model_fields))
        return data


