"""Numpy versions of the few neural-network functions the torch-free paths need.

A one-off ``gotpr locate`` embeds one query graph (:mod:`gotpr.model.query_encoder`) and
maybe a few unseen labels (:mod:`gotpr.labels.minilm`); importing torch for that costs
more than everything else the query does. These match torch's functions to float32
rounding (tests hold both encoders equal to their torch originals to 1e-5).
"""

from __future__ import annotations

import numpy as np

# Abramowitz & Stegun 7.1.26: 1 - erf(z) = poly(t) exp(-z^2), t = 1 / (1 + p z),
# for z >= 0, absolute error below 1.5e-7 (numpy has no erf of its own).
_AS_P = 0.3275911
_AS_COEFFS = (0.254829592, -0.284496736, 1.421413741, -1.453152027, 1.061405429)

#: Beyond this |z|, 1 - erf(z) < 1.6e-8 is under half a float32 ulp of 1, so erf
#: rounds to +-1 anyway; clipping there keeps exp(-z^2) out of the subnormal
#: range, where float arithmetic is many times slower.
_ERF_SATURATES = 4.0


def _half_erf_abs(z: np.ndarray) -> np.ndarray:
    """``erf(|z|) / 2`` as a new float32 array (Abramowitz & Stegun 7.1.26)."""
    a = np.abs(z)
    np.minimum(a, np.float32(_ERF_SATURATES), out=a)
    t = a * np.float32(_AS_P)
    t += np.float32(1.0)
    np.reciprocal(t, out=t)
    poly = t * np.float32(_AS_COEFFS[-1])
    for c in reversed(_AS_COEFFS[:-1]):  # Horner; the polynomial has no constant term
        poly += np.float32(c)
        poly *= t
    a *= a
    np.negative(a, out=a)
    np.exp(a, out=a)
    poly *= a  # 1 - erf(|z|)
    poly *= np.float32(-0.5)
    poly += np.float32(0.5)
    return poly


def erf(x: np.ndarray) -> np.ndarray:
    """Error function of a float32 array, elementwise.

    Abramowitz & Stegun 7.1.26 (absolute error 1.5e-7) evaluated in float32:
    absolute error below 6e-7, most of it float32 rounding in ``1 - poly *
    exp`` near 0, where :func:`gelu` multiplies it by ``x / 2`` again.

    Parameters
    ----------
    x
        Values, cast to float32.

    Returns
    -------
    numpy.ndarray
        ``erf(x)``, float32.
    """
    x = np.asarray(x, dtype=np.float32)
    half = _half_erf_abs(x)
    np.copysign(half, x, out=half)
    half *= np.float32(2.0)
    return half


def gelu(x: np.ndarray) -> np.ndarray:
    """BERT's ``"gelu"``: the exact form ``x / 2 * (1 + erf(x / sqrt 2))``, float32.

    The sign is applied with ``copysign`` rather than ``np.where``, which is
    several times slower on arrays of mixed signs.
    """
    x = np.asarray(x, dtype=np.float32)
    phi = _half_erf_abs(x * np.float32(1.0 / np.sqrt(2.0)))
    np.copysign(phi, x, out=phi)
    phi += np.float32(0.5)  # the normal CDF at x
    phi *= x
    return phi


def layer_norm(x: np.ndarray, weight: np.ndarray, bias: np.ndarray, eps: float) -> np.ndarray:
    """LayerNorm over the last axis, biased variance as torch; overwrites nothing."""
    centred = x - x.mean(axis=-1, keepdims=True)
    var = np.einsum("...i,...i->...", centred, centred)[..., None]
    var *= np.float32(1.0 / x.shape[-1])
    var += np.float32(eps)
    np.sqrt(var, out=var)
    centred /= var
    centred *= weight
    centred += bias
    return centred


def l2_normalize(x: np.ndarray, eps: float = 1e-12) -> np.ndarray:
    """Rows scaled to unit length (``torch.nn.functional.normalize``: norms clamped at eps)."""
    norm = np.linalg.norm(x, axis=-1, keepdims=True)
    return x / np.maximum(norm, np.float32(eps))
