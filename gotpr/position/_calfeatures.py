"""A calibrator's features by name: the answer's own or ``log1p`` of one, as a matrix.

Private to :mod:`gotpr.position.calibration`: :func:`matrix` reads the named features of
each row (failing on a missing or non-finite one), :func:`raw_name` the answer's feature
that a ``log1p(name)`` reads, :func:`log_candidates` the logs worth trying, and
:func:`hits` the rows' outcomes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from gotpr.errors import GotprError


def log_candidates(rows: Sequence[Mapping], names: Sequence[str]) -> list[str]:
    """``log1p(name)`` for each feature that is never negative in ``rows`` (spreads and
    radii have long tails: the log of one can fit where the feature itself does not)."""
    return [f"log1p({n})" for n in names
            if all(float(r["features"][n]) >= 0 for r in rows)]


def hits(rows: Sequence[Mapping]) -> np.ndarray:
    """Each row's ``hit`` (the top answer within 25 m) as 1.0 or 0.0."""
    return np.asarray([bool(r["hit"]) for r in rows], float)


def raw_name(name: str) -> str:
    return name[6:-1] if name.startswith("log1p(") and name.endswith(")") else name


def _value(feats: Mapping[str, float], name: str) -> float:
    raw = raw_name(name)
    v = float(feats[raw])
    return math.log1p(max(v, 0.0)) if raw != name else v


def matrix(rows: Sequence[Mapping], names: Sequence[str]) -> np.ndarray:
    out = np.empty((len(rows), len(names)), float)
    for i, r in enumerate(rows):
        feats = r["features"]
        missing = [raw_name(n) for n in names if raw_name(n) not in feats]
        if missing:
            raise GotprError(f"confidence features missing: {', '.join(missing)} (the "
                             f"calibrator uses {', '.join(names)})")
        out[i] = [_value(feats, n) for n in names]
    if not np.isfinite(out).all():
        raise GotprError("confidence features must be finite numbers")
    return out

