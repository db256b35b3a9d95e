"""The bisection engine on analytic providers with exactly known answers."""

from __future__ import annotations

import numpy as np
import pytest

from dvc_pin.certifier import Outcome, Provider, certify
from dvc_pin.errors import BadParameterError


class CirclePoint(Provider):
    """A point on the unit circle at angle q[0], and half-planes y <= h_c (one per channel).

    Clearance of channel c: h_c - y (the distance to the line y = h_c, positive below it).
    Bound: the arc length |Δq| — exact, so it is an upper bound by construction.
    """

    def __init__(self, heights):
        self.heights = np.asarray(heights, dtype=float)
        self.n_channels = len(self.heights)
        self.evaluated = np.zeros(self.n_channels, dtype=int)

    def channel_name(self, channel):
        return f"y<={self.heights[channel]}"

    def evaluate(self, q, channels, s):
        self.evaluated[channels] += 1
        return self.heights[channels] - np.sin(q[0]), None

    def bound(self, q_a, pa, q_b, pb, channels):
        return np.full(len(channels), abs(q_b[0] - q_a[0]))


def _dense_min_clearance(provider, q_a, q_b, n=20001):
    s = np.linspace(0, 1, n)
    y = np.sin(q_a[0] + s * (q_b[0] - q_a[0]))
    return (provider.heights[:, None] - y[None, :]).min()


def test_clear_segment_is_certified():
    provider = CirclePoint([0.9])
    result = certify(provider, np.array([-0.5]), np.array([0.5]))
    assert result.certified and result.outcome is Outcome.CERTIFIED
    assert result.witness is None
    assert result.evaluations >= 1 and result.samples >= 2
    assert result.min_sampled_clearance == pytest.approx(0.9 - np.sin(0.5))


def test_crossing_segment_fails_with_witness():
    provider = CirclePoint([0.5])
    result = certify(provider, np.array([0.0]), np.array([np.pi - 0.2]))
    assert not result.certified
    assert result.outcome is Outcome.VIOLATION
    assert np.sin(result.witness.q[0]) >= 0.5 - 1e-6
    assert result.witness.channel_name == "y<=0.5"


def test_endpoint_violation():
    result = certify(CirclePoint([0.1]), np.array([0.5]), np.array([0.0]))
    assert not result.certified and result.outcome is Outcome.ENDPOINT
    assert result.witness.s == 0.0


def test_grazing_within_tolerance_is_not_certified():
    # The top of the circle reaches y = 1; the line sits 1e-7 above it.
    provider = CirclePoint([1.0 + 1e-7])
    result = certify(provider, np.array([np.pi / 2 - 0.3]), np.array([np.pi / 2 + 0.3]), tolerance=1e-6)
    assert not result.certified
    assert result.outcome is Outcome.GRAZING


def test_threshold_is_kept():
    provider = CirclePoint([1.05])
    q_a, q_b = np.array([np.pi / 2 - 0.3]), np.array([np.pi / 2 + 0.3])
    assert certify(provider, q_a, q_b).certified
    padded = certify(provider, q_a, q_b, threshold=0.07)
    assert not padded.certified and padded.outcome is Outcome.MARGIN


def test_cap_is_never_certified():
    provider = CirclePoint([1.0 + 2e-6])
    result = certify(
        provider, np.array([np.pi / 2 - 1.0]), np.array([np.pi / 2 + 1.0]), max_evaluations=10
    )
    assert not result.certified and result.outcome is Outcome.CAP
    assert result.evaluations <= 11


def test_recursion_is_per_channel():
    # Channel 0 is far (certified on the whole segment); channel 1 is close and needs bisection.
    provider = CirclePoint([5.0, 1.0 + 1e-3])
    result = certify(provider, np.array([0.2]), np.array([2.9]))
    assert result.certified
    assert provider.evaluated[0] == 2  # the two endpoints only
    assert provider.evaluated[1] > 10


def test_record_tree():
    provider = CirclePoint([1.01])
    result = certify(provider, np.array([0.5]), np.array([2.5]), record=True)
    assert result.certified and result.tree
    assert result.tree[0].s_a == 0.0 and result.tree[0].s_b == 1.0
    leaves = [n for n in result.tree if n.certified == n.tested]
    assert sum(n.s_b - n.s_a for n in leaves) == pytest.approx(1.0)
    assert max(n.depth for n in result.tree) == result.max_depth


def test_bad_parameters():
    provider = CirclePoint([1.0])
    with pytest.raises(BadParameterError, match="tolerance"):
        certify(provider, np.zeros(1), np.ones(1), tolerance=0.0)
    with pytest.raises(BadParameterError, match="threshold"):
        certify(provider, np.zeros(1), np.ones(1), threshold=-1.0)
    with pytest.raises(BadParameterError, match="max_evaluations"):
        certify(provider, np.zeros(1), np.ones(1), max_evaluations=0)


def test_soundness_against_dense_sampling():
    rng = np.random.default_rng(0)
    for _ in range(500):
        heights = rng.uniform(0.2, 1.2, size=2)
        q_a, q_b = rng.uniform(-1, 4, size=(2, 1))
        provider = CirclePoint(heights)
        result = certify(provider, q_a, q_b, tolerance=1e-6)
        dense = _dense_min_clearance(provider, q_a, q_b)
        if dense <= 0:
            assert not result.certified
        if result.certified:
            assert dense > 0
            # the certified clearance bound: below the true minimum, positive, below the samples
            assert 0.0 < result.clearance_lower_bound <= dense + 1e-12
            assert result.clearance_lower_bound <= result.min_sampled_clearance
        else:
            assert np.isnan(result.clearance_lower_bound)
