"""Strict JSON for every output of the project: a number that is not finite (no crossing
found, no stable speed, an estimate not valid yet) is ``null``, never ``NaN`` or
``Infinity`` (which are not JSON, and which most readers other than Python's refuse).

The one home of that rule: the CLI's ``--json`` (:mod:`nip_twin.cli.output`), the figures'
data files (:mod:`nip_twin.plots`), the fit's ``.fit.json``, the trend, the web marks and
the Foxglove view all go through :func:`finite` / :func:`dumps`. Standard library only.
"""

from __future__ import annotations

import json
import math

__all__ = ["finite", "dumps"]


def finite(obj):
    """``obj`` with every non-finite float as None, through dicts, lists, tuples, numpy
    scalars and arrays (arrays become lists)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    if isinstance(obj, (str, bytes, bool, int)) or obj is None:
        return obj
    if hasattr(obj, "dtype") and getattr(obj, "shape", None) == ():   # numpy scalar
        return finite(obj.item())
    if hasattr(obj, "tolist"):                                          # numpy array
        return finite(obj.tolist())
    return obj


def dumps(obj, indent: int | None = 2) -> str:
    """JSON text of ``obj`` with NaN/±inf as null; anything else non-JSON is a TypeError
    (``default=float`` only for number-like objects such as numpy scalars)."""
    return json.dumps(finite(obj), indent=indent, allow_nan=False, default=float)
