"""The contract between the bisection engine and what it certifies.

A :class:`Provider` describes one check of one segment ``q(s) = q_a + s (q_b - q_a)``,
``s`` in [0, 1], as a set of *channels* ``c`` (a frustum, a pair of geometries, a sight
segment and an obstacle, ...). For each channel it gives two things:

- a *clearance* ``d_c(q)`` (:meth:`Provider.evaluate`): positive when the channel is
  safe at ``q``, ``<= 0`` when it is violated, and a true *lower bound* on the distance
  the relevant point (or body) must travel, relative to what it must not touch, before
  the channel is violated;
- a *bound* ``ℓ_c(q_a', q_b')`` (:meth:`Provider.bound`): an *upper bound* on the length
  of the path that point travels, relative to the same thing, while the configuration
  moves linearly over a piece ``[q_a', q_b']`` of the segment.

With these, Eq. (1) of the paper (Schwarzer et al.'s test) is sound: if
``ℓ_c < d_c(q_a') + d_c(q_b')`` the channel cannot be violated on the piece, because a
violation at some ``s*`` would need a path at least ``d_c(q_a')`` long to get there and
at least ``d_c(q_b')`` long to get on to the piece's end.

A provider object is made for one check (the checkers' ``provider(...)`` methods build a
new one each time), so whatever it remembers between :meth:`Provider.begin_segment`
and the last :meth:`Provider.evaluate` belongs to that check alone: two threads
checking two segments never share one.
"""

from __future__ import annotations

import abc
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["Provider"]


class Provider(abc.ABC):
    """Clearances ``d_c(q)`` and travel bounds ``ℓ_c`` of one check, for :func:`~dvc_pin.certifier.certify`.

    Attributes:
        n_channels: how many channels the check has (indices ``0 … n_channels - 1``).
        has_second_test: True when :meth:`second_test` is implemented (False here).
    """

    n_channels: int = 0
    has_second_test: bool = False

    @abc.abstractmethod
    def channel_name(self, channel: int) -> str:
        """A human-readable name of one channel (e.g. ``"link_4 / bin/wall_x-"``)."""

    def begin_segment(self, q_a: np.ndarray, q_b: np.ndarray) -> None:  # noqa: B027 - optional hook
        """Called once, before any evaluation, with the segment's two ends.

        The default does nothing. A provider may prepare per-segment constants here (its
        joint steps ``|q_b - q_a|``, say): every later call of :meth:`evaluate` then
        carries the sample's parameter ``s``, and a piece ``[s_0, s_1]`` moves each joint
        by ``(s_1 - s_0) |q_b - q_a|``.
        """

    @abc.abstractmethod
    def evaluate(self, q: np.ndarray, channels: np.ndarray, s: float) -> tuple[ArrayLike, Any]:
        """Clearances ``d_c(q)`` of ``channels`` at ``q`` (same order) and a payload.

        Args:
            q: the configuration, ``q_a + s (q_b - q_a)`` of the segment given to
                :meth:`begin_segment`.
            channels: indices of the channels wanted (the engine asks only for those
                still open on the piece being split).
            s: ``q``'s parameter on the segment, in [0, 1].

        Returns:
            ``(d, payload)``: ``d`` a sequence of ``len(channels)`` clearances [m], each a
            lower bound on the distance to violating the channel (``<= 0``: violated);
            ``payload`` anything :meth:`bound` needs of this sample (Jacobians, radii).
        """

    @abc.abstractmethod
    def bound(
        self,
        q_a: np.ndarray,
        payload_a: Any,
        q_b: np.ndarray,
        payload_b: Any,
        channels: np.ndarray,
    ) -> ArrayLike:
        """Upper bounds ``ℓ_c`` on each channel's travel along the piece ``[q_a, q_b]`` [m].

        ``q_a`` and ``q_b`` are two samples of the segment (their payloads from
        :meth:`evaluate`); the motion between them is linear in joint space. Every value
        must be at least the length of the path of the channel's point relative to what
        it must not touch — the engine's soundness rests on it.
        """

    def second_test(
        self,
        q_a: np.ndarray,
        payload_a: Any,
        q_b: np.ndarray,
        payload_b: Any,
        channels: np.ndarray,
        threshold: float,
    ) -> ArrayLike:
        """A second sufficient test, tried on the channels Eq. (1) left open on a piece.

        Used only with ``certify(..., second_test=True)`` and only when
        :attr:`has_second_test` is True; called right after :meth:`bound` on the same
        piece. Returns one bool per channel: True only if the channel provably keeps a
        clearance above ``threshold`` on the whole piece.

        Raises:
            NotImplementedError: the default; providers with a second test override it.
        """
        raise NotImplementedError(f"{type(self).__name__} has no second test")
