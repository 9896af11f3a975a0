"""Elementwise nonlinear functions of the sliding-mode controllers (SPEC.md §5).

All functions act elementwise on arrays and accept scalars or arrays for their exponents
and thresholds (broadcast against the argument).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["fal", "sat", "sig"]


def sig(v: ArrayLike, a: ArrayLike) -> np.ndarray:
    """Signed power ``sig^a(v) = |v|^a sign(v)``.

    Parameters
    ----------
    v : array_like
        Argument (any unit).
    a : array_like
        Exponent (-), positive; ``sig^a(0) = 0``.
    """
    v = np.asarray(v, dtype=float)
    return np.sign(v) * np.abs(v) ** a


def fal(s: ArrayLike, k1: ArrayLike, delta: ArrayLike) -> np.ndarray:
    """Power reaching function of Eq. 43 (SPEC.md §5).

    ``fal(s) = |s|^k1 sign(s)`` for ``|s| > delta`` and ``s / delta^(1 - k1)`` for
    ``|s| <= delta``: continuous, odd, increasing, linear with slope ``delta^(k1 - 1)``
    near zero.

    Parameters
    ----------
    s : array_like
        Sliding variable (m or rad).
    k1 : array_like
        Exponent, ``0 < k1 < 1`` (-).
    delta : array_like
        Half-width of the linear zone, ``0 < delta < 1`` (same unit as ``s``).
    """
    s = np.asarray(s, dtype=float)
    inside = np.abs(s) <= delta
    return np.where(inside, s * np.asarray(delta, dtype=float) ** (np.asarray(k1) - 1.0), sig(s, k1))


def sat(v: ArrayLike) -> np.ndarray:
    """Unit saturation ``clip(v, -1, 1)`` (the boundary-layer replacement of ``sign``)."""
    return np.clip(np.asarray(v, dtype=float), -1.0, 1.0)
