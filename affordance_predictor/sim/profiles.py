"""Time profiles of human movement."""

from __future__ import annotations

import numpy as np


def minimum_jerk(tau: np.ndarray) -> np.ndarray:
    """s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 (Flash & Hogan 1985); peak speed 1.875 x mean."""
    t = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    return t ** 3 * (10.0 - 15.0 * t + 6.0 * t * t)


def skewed_minimum_jerk(tau: np.ndarray, accel_fraction: float = 0.4) -> np.ndarray:
    """Minimum jerk on warped time so the speed peak falls at ``accel_fraction`` of the movement:
    grasps decelerate longer than they accelerate (about 40 % / 60 %, Jeannerod 1984)."""
    t = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    power = np.log(0.5) / np.log(accel_fraction)
    return minimum_jerk(t ** power)
