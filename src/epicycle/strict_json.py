"""Strict JSON (RFC 8259) for every file and every ``--json`` output: no NaN or Infinity.

:func:`jsonable` turns numpy scalars and arrays into numbers and lists and a non-finite number into
``null``, recording its path in ``reasons`` unless the object holding it carries a ``reason`` field
of its own; :func:`dumps` is ``json.dumps(jsonable(obj), allow_nan=False)``.
"""

from __future__ import annotations

import json
import math

__all__ = ["jsonable", "dumps"]


def jsonable(obj, path="", reasons=None):
    reasons = {} if reasons is None else reasons
    if isinstance(obj, dict):
        out = {str(k): jsonable(v, f"{path}.{k}" if path else str(k), reasons) for k, v in obj.items()}
        if "reason" in out:
            for k in out:
                reasons.pop(f"{path}.{k}" if path else k, None)
        return out
    if isinstance(obj, (list, tuple)):
        return [jsonable(v, f"{path}[{i}]", reasons) for i, v in enumerate(obj)]
    if hasattr(obj, "tolist") and not isinstance(obj, (str, bytes)):
        return jsonable(obj.tolist(), path, reasons)
    if isinstance(obj, bool) or obj is None or isinstance(obj, (str, int)):
        return obj
    try:
        v = float(obj)
    except (TypeError, ValueError):
        return str(obj)
    if not math.isfinite(v):
        reasons[path] = f"not a finite number ({v})"
        return None
    return v


def dumps(obj, **kw) -> str:
    """Strict JSON text of ``obj`` (non-finite numbers as null)."""
    return json.dumps(jsonable(obj), allow_nan=False, **kw)
