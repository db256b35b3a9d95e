"""How fast this host runs the calls a collision check is made of, beside the reference figures.

The wall-clock aims of the benchmarks (the eager bin build's "<= 6 s on 2 cores") were
set on this project's 2-core machine at its usual speed, where Pinocchio's forward
kinematics of the IRB6600 takes about 0.5 µs and ``pin.computeDistances`` about 0.4 µs
per primitive pair. The same code has run 1.3-4x slower on other days, so a figure in
seconds means little without the host's speed measured in the same run: this module
times those two calls and says how much slower (or faster) than the reference they ran.
The factor is a guide for reading a wall-clock figure, not a correction of it: compare
two builds by running both in one session.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

REFERENCE_FK_US = 0.5  # [µs] forward kinematics of the IRB6600, the reference machine
REFERENCE_PAIR_US = 0.4  # [µs] pin.computeDistances per primitive pair, the reference machine


@dataclass(frozen=True)
class HostSpeed:
    """Microseconds per call on this host, and the factor against the reference figures."""

    fk_us: float
    pair_us: float

    @property
    def factor(self) -> float:
        """How many times slower than the reference (geometric mean of the two calls)."""
        return float(np.sqrt(self.fk_us / REFERENCE_FK_US * self.pair_us / REFERENCE_PAIR_US))

    def describe(self) -> str:
        """One line: both timings, the reference's, and the factor."""
        return (f"host speed: forward kinematics {self.fk_us:.2f} µs, coal {self.pair_us:.2f} µs a pair "
                f"(reference {REFERENCE_FK_US}, {REFERENCE_PAIR_US}): "
                f"{self.factor:.2f}x the reference's time")


def _best_us(call, repeats: int, rounds: int = 5) -> float:
    """The fastest of ``rounds`` mean times of ``repeats`` calls [µs]."""
    best = np.inf
    for _ in range(rounds):
        t = time.perf_counter()
        for _ in range(repeats):
            call()
        best = min(best, (time.perf_counter() - t) / repeats)
    return 1e6 * best


def host_speed(checker, q: np.ndarray, repeats: int = 2000) -> HostSpeed:
    """Time forward kinematics and ``computeDistances`` (all of ``checker``'s pairs) at ``q``."""
    model, geometry_model = checker.model, checker.geometry_model
    data, geometry_data = model.createData(), pin.GeometryData(geometry_model)
    q = np.asarray(q, dtype=float)
    fk = _best_us(lambda: pin.forwardKinematics(model, data, q), repeats)
    pairs = max(1, len(geometry_model.collisionPairs))
    distances = _best_us(lambda: pin.computeDistances(model, data, geometry_model, geometry_data, q),
                         repeats // 4)
    return HostSpeed(fk, distances / pairs)
