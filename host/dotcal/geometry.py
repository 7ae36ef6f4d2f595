"""Rotations in Rodrigues form (OpenCV's rvec), shared by the rigs, the
report, the work-plane pose and the drift check."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def rotation_matrix(rvec: Sequence[float] | np.ndarray) -> np.ndarray:
    """Rodrigues vector -> rotation matrix."""
    r = np.asarray(rvec, dtype=float).reshape(3)
    theta = float(np.linalg.norm(r))
    if theta < 1e-12:
        return np.eye(3)
    k = r / theta
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(theta) * kx + (1.0 - math.cos(theta)) * (kx @ kx)


def rotation_vector(rot: np.ndarray) -> np.ndarray:
    """Rotation matrix -> Rodrigues vector (inverse of rotation_matrix)."""
    w = np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]])
    sin_t = float(np.linalg.norm(w)) / 2.0
    cos_t = (float(np.trace(rot)) - 1.0) / 2.0
    theta = math.atan2(sin_t, cos_t)
    if sin_t > 1e-7:
        return w * (theta / (2.0 * sin_t))
    if cos_t > 0.0:
        return w / 2.0  # tiny angle: sin t ~ t
    # Half a turn: R = 2 k k^T - I, so the axis comes from the symmetric part.
    sym = (rot + np.eye(3)) / 2.0
    i = int(np.argmax(np.diag(sym)))
    axis = sym[:, i] / math.sqrt(max(sym[i, i], 1e-300))
    if float(axis @ w) < 0.0:
        axis = -axis
    return axis * theta
