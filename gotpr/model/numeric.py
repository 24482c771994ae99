"""Numpy versions of the few neural-network functions the torch-free query paths need.

A one-off ``gotpr locate`` embeds one query graph (:mod:`gotpr.model.query_encoder`) and
at most a few unseen labels (:mod:`gotpr.retrieval.minilm`); importing torch for that
costs more than everything else the query does. These functions match torch's to float
rounding (tests hold both paths equal to 1e-5).
"""

from __future__ import annotations

import numpy as np

# Abramowitz & Stegun 7.1.26: |error| <= 1.5e-7 on the whole line, below float32's
# resolution near 1, which is where GELU reads it.
_P = 0.3275911
_A = (0.254829592, -0.284496736, 1.421413741, -1.453152027, 1.061405429)


def erf(x: np.ndarray) -> np.ndarray:
    """The error function, elementwise (numpy has none; scipy costs 0.4 s to import)."""
    x = np.asarray(x)
    # float64 inside: in float32, 1 - poly * exp(-x^2) loses digits near 0
    a = np.abs(x, dtype=np.float64)
    t = 1.0 / (1.0 + _P * a)
    poly = t * (_A[0] + t * (_A[1] + t * (_A[2] + t * (_A[3] + t * _A[4]))))
    return np.copysign(1.0 - poly * np.exp(-a * a), x).astype(x.dtype, copy=False)


def gelu(x: np.ndarray) -> np.ndarray:
    """GELU in its exact (erf) form, as ``torch.nn.functional.gelu`` and BERT's "gelu"."""
    return 0.5 * x * (1.0 + erf(x * np.float32(1 / np.sqrt(2.0))))


def layer_norm(x: np.ndarray, weight: np.ndarray, bias: np.ndarray, eps: float) -> np.ndarray:
    """LayerNorm over the last axis (biased variance, as torch)."""
    mean = x.mean(-1, keepdims=True)
    centred = x - mean
    var = (centred * centred).mean(-1, keepdims=True)
    return centred / np.sqrt(var + np.float32(eps)) * weight + bias


def l2_normalize(x: np.ndarray, eps: float = 1e-12) -> np.ndarray:
    """Rows scaled to unit length (``torch.nn.functional.normalize``: norms clamped at eps)."""
    norm = np.linalg.norm(x, axis=-1, keepdims=True)
    return x / np.maximum(norm, np.float32(eps))
