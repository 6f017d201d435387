"""The smooth saturation of Eq. 32's clip, for continuation (``sharpness`` of the PMP problem).

``smooth_clip(x, lo, up, k) = x − sp(k(x − up))/k + sp(k(lo − x))/k`` with sp the
softplus: the exact clip as k → ∞, smooth for finite k (a band of width ~1/k in torque
units around each bound).
"""

from __future__ import annotations

import numpy as np


def _softplus(x: np.ndarray) -> np.ndarray:
    return np.logaddexp(0.0, x)


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * x))


def smooth_clip(x: np.ndarray, lo: np.ndarray, up: np.ndarray, k: float) -> np.ndarray:
    """Smooth saturation of ``x`` into [lo, up]: x − sp(k(x−up))/k + sp(k(lo−x))/k."""
    return x - _softplus(k * (x - up)) / k + _softplus(k * (lo - x)) / k


def smooth_clip_weights(x, lo, up, k):
    """∂/∂lo and ∂/∂up of :func:`smooth_clip` (their sum with ∂/∂x is 1)."""
    return _sigmoid(k * (lo - x)), _sigmoid(k * (x - up))


__all__ = ["smooth_clip", "smooth_clip_weights"]
