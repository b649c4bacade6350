"""JSON output that is always valid JSON: NaN / Infinity become null (``--json`` of every command).

``json.dumps`` writes ``NaN`` for a float NaN, which no JSON parser accepts; ``dumps`` here converts
non-finite floats (and numpy scalars / arrays) first and then refuses any that remain.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

__all__ = ["json_safe", "dumps"]


def json_safe(obj: Any) -> Any:
    """A copy of ``obj`` with non-finite floats as None, numpy values as Python ones, tuples / sets as lists."""
    if isinstance(obj, bool) or obj is None or isinstance(obj, (int, str)):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, np.generic):
        return json_safe(obj.item())
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, dict):
        return {str(k) if not isinstance(k, (str, int, float, bool)) else k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [json_safe(v) for v in obj]
    if hasattr(obj, "__dict__") and not isinstance(obj, type):
        return json_safe(vars(obj))
    return str(obj)


def dumps(obj: Any, **kwargs) -> str:
    """``json.dumps`` of ``json_safe(obj)``, never NaN / Infinity."""
    return json.dumps(json_safe(obj), allow_nan=False, **kwargs)
