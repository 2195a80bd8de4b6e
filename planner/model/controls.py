"""Controls as the model states them: a control's clean value, and a problem whose every finger
has its ``controls`` set."""

from __future__ import annotations

import copy
from typing import Any


def control_value(b: Any) -> int | float:
    """A control as the grasp lists it: an int when it is 0 or 1 (every binary control), else the
    real of a continuous finger."""
    x = float(b)
    return int(x) if x in (0.0, 1.0) else x


def with_controls(data: dict, controls: str) -> dict:
    """A copy of a problem (JSON) with every finger's ``controls`` set (``"continuous"``:
    docs/conventions.md, continuous controls) and ``options.method`` back to ``auto``."""
    out = copy.deepcopy(data)
    for f in out["hand"]["fingers"]:
        f["controls"] = controls
    out.setdefault("options", {})["method"] = "auto"
    return out
