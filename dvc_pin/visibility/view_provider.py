"""The provider of a visibility check with extent or line of sight: frustum and sight channels.

One provider, one bisection: the engine splits a piece where *any* channel needs it.
For a target of ``k`` points (one for a point or a ball) sharing a radius ρ
(:class:`~dvc_pin.targets.TargetSet`), and ``m`` occluders (the scene's obstacles, then
the robot's non-excluded geometries; ``m = 0`` without occlusion), the channels are

- ``i`` in ``0 … k−1``: point ``i`` in the frustum. Its clearance is the frustum
  provider's ``d(p_i)`` minus ρ (a ball lies in the frustum iff its centre is ρ inside
  every face, :mod:`dvc_pin.targets`) and its ℓ is the frustum provider's bound on the
  centre's travel in the camera frame (the ball moves rigidly with it);
- ``k + i m + j``: point ``i``'s sight capsule against occluder ``j``, clearance
  ``min(d, r − e)`` and ℓ the camera centre's travel ``L_c`` (obstacle) or
  ``L_c + L_B`` (robot link), derived in :mod:`dvc_pin.visibility.occlusion`.

Each point's frustum channel has a :class:`~dvc_pin.visibility.provider.FrustumProvider`
of its own (its state is per point); the sight channels share one kinematics call per
sample.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from dvc_pin.certifier import Provider
from dvc_pin.targets import TargetSet
from dvc_pin.visibility.provider import FrustumProvider

if TYPE_CHECKING:
    from dvc_pin.visibility.checker import VisibilityChecker
    from dvc_pin.visibility.occlusion import SightModel

__all__ = ["ViewProvider"]

_ONE = np.zeros(1, dtype=np.intp)


class ViewProvider(Provider):
    """Frustum channels of ``k`` points (with a radius) and their line-of-sight channels.

    Args:
        checker: the checker (read only).
        target: the target's points and radius.
        data: a Pinocchio ``Data`` of this thread (for the frustum providers).
        sight: the checker's :class:`~dvc_pin.visibility.occlusion.SightModel`, or None.
        sight_data: a second ``Data`` and a ``GeometryData`` of the sight model, this
            thread's (None without occlusion).

    Attributes:
        calls: kinematics calls (the frustum providers' and the sight samples').
    """

    def __init__(
        self,
        checker: VisibilityChecker,
        target: TargetSet,
        data: pin.Data,
        sight: SightModel | None = None,
        sight_data: tuple[pin.Data, pin.GeometryData] | None = None,
    ):
        self.target = target
        self.k = k = target.size
        self.radius = float(target.radius)
        self.frustums = [FrustumProvider(checker, p, data) for p in target.points]
        self.sight = sight
        self.m = m = 0 if sight is None else sight.n_occluders
        self.n_channels = k + k * m
        self._n_obstacles = 0 if sight is None else sight.n_obstacles
        self._sight_data = sight_data
        self._sight_calls = 0
        self.has_second_test = bool(checker.derivative_test)

    @property
    def calls(self) -> int:
        """Kinematics calls so far (FK + Jacobian per frustum sample, FK per sight sample)."""
        return sum(f.calls for f in self.frustums) + self._sight_calls

    def set_direction(self, dq: np.ndarray) -> None:
        """The segment's joint displacement, for every point's frustum provider."""
        for f in self.frustums:
            f.set_direction(dq)

    # ------------------------------------------------------------ channels
    def point_of(self, channel: int) -> int:
        """The target point (index) a channel belongs to."""
        return channel if channel < self.k else (channel - self.k) // self.m

    def occluder_of(self, channel: int) -> str | None:
        """The occluder's name of a sight channel; None for a frustum channel."""
        if channel < self.k or self.sight is None:
            return None
        return self.sight.names[(channel - self.k) % self.m]

    def channel_name(self, channel: int) -> str:
        """``"frustum"`` or ``"sight / <occluder>"`` (``"point i: …"`` for a point set)."""
        label = self.target.describe(self.point_of(channel))
        prefix = f"{label}: " if label else ""
        occluder = self.occluder_of(channel)
        return f"{prefix}frustum" if occluder is None else f"{prefix}sight / {occluder}"

    # ---------------------------------------------------------- evaluation
    def evaluate(self, q: np.ndarray, channels: np.ndarray, s: float = 0.0) -> tuple[np.ndarray, Any]:
        """Clearances of ``channels`` at ``q`` and the payload (per-point frustum payloads, sight sample)."""
        k, m = self.k, self.m
        chans = np.asarray(channels, dtype=np.intp)
        d = np.empty(chans.size)
        frustum_payloads: list[Any] = [None] * k
        is_frustum = chans < k
        for pos in np.flatnonzero(is_frustum).tolist():
            i = int(chans[pos])
            di, frustum_payloads[i] = self.frustums[i].evaluate(q, _ONE, s)
            d[pos] = float(di[0]) - self.radius
        sample = None
        sight_pos = np.flatnonzero(~is_frustum)
        if sight_pos.size:
            sight = self.sight
            assert sight is not None and self._sight_data is not None  # channels >= k need it
            sample = sight.sample(q, *self._sight_data)
            self._sight_calls += 1
            local = chans[sight_pos] - k
            points, occluders = local // m, local % m
            for i in np.unique(points).tolist():
                here = np.flatnonzero(points == i)
                d[sight_pos[here]] = sight.distances(
                    sample, self.target.points[i], self.radius, occluders[here].tolist()
                )
        return d, (frustum_payloads, sample)

    def bound(self, q_a, payload_a, q_b, payload_b, channels):
        """ℓ of each channel on ``[q_a, q_b]`` (see the module)."""
        k, m = self.k, self.m
        chans = np.asarray(channels, dtype=np.intp)
        ell = np.empty(chans.size)
        fa, sa = payload_a
        fb, sb = payload_b
        is_frustum = chans < k
        for pos in np.flatnonzero(is_frustum).tolist():
            i = int(chans[pos])
            ell[pos] = float(self.frustums[i].bound(q_a, fa[i], q_b, fb[i], _ONE)[0])
        sight_pos = np.flatnonzero(~is_frustum)
        if sight_pos.size:
            assert self.sight is not None
            L_c, L_links = self.sight.travel(sa, sb, q_b - q_a)
            occluders = (chans[sight_pos] - k) % m
            extra = np.zeros(sight_pos.size)
            on_link = occluders >= self._n_obstacles
            extra[on_link] = L_links[occluders[on_link] - self._n_obstacles]
            ell[sight_pos] = L_c + extra
        return ell

    def second_test(self, q_a, payload_a, q_b, payload_b, channels, threshold):
        """The frustum providers' derivative test on frustum channels (shifted by ρ); False on sight ones."""
        out = []
        for c in np.asarray(channels, dtype=np.intp).tolist():
            if c >= self.k:
                out.append(False)
                continue
            f = self.frustums[c]
            ok = f.second_test(q_a, payload_a[0][c], q_b, payload_b[0][c], _ONE, threshold + self.radius)
            out.append(bool(ok[0]))
        return out
