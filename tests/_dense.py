"""Dense re-checks shared by the collision tests: what a segment's samples measure."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def dense_min_distance(checker, q_a, q_b, n=2001):
    """The smallest exact pair distance of the checker's geometry at ``n`` evenly spaced configurations."""
    model, data, gm, gd = checker.model, checker.data, checker.geometry_model, checker.geometry_data
    lowest = np.inf
    for s in np.linspace(0.0, 1.0, n):
        pin.computeDistances(model, data, gm, gd, q_a + s * (q_b - q_a))
        lowest = min(lowest, min(r.min_distance for r in gd.distanceResults))
    return lowest
