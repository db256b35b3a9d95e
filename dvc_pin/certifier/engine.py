"""The one bisection engine behind every certified check (Schwarzer et al.; paper Eq. (1)).

A *provider* turns a joint-space segment into numbers the engine can reason about:

- a *clearance* ``d_c(q)`` for each of its channels ``c`` (a frustum face or the whole
  frustum for visibility; a pair of geometries for collision), positive when the
  channel is safe and ``<= 0`` when it is violated, and a true lower bound on the
  distance the relevant point must travel to violate it;
- a *bound* ``ℓ_c(q_a, q_b)``: an upper bound on the length of the path the relevant
  point travels, relative to the thing it must not touch, while the joints move
  linearly from ``q_a`` to ``q_b``.

Eq. (1): if ``ℓ_c < d_c(q_a) + d_c(q_b)`` the channel cannot be violated on the
segment. Proof: a violation at ``s*`` needs the point to travel at least
``d_c(q_a)`` to get there from ``q_a`` and at least ``d_c(q_b)`` to get from there to
``q_b``, so the whole path would be at least ``d_c(q_a) + d_c(q_b)`` long. With a
*threshold* ``t`` (a padding to keep), the same argument on ``d_c - t`` gives
``ℓ_c < d_c(q_a) + d_c(q_b) - 2t``.

When the test fails the segment is split at its midpoint and the channels that failed
(only those: recursion is per channel) are tested on both halves. A sample whose
clearance is ``<= t + tolerance`` ends the check: the motion is not certified. As
halves shrink, every sound bound shrinks with them while ``d_a + d_b - 2t`` stays above
``2 * tolerance``, so the recursion ends; an evaluation cap ends it too, as *not*
certified. The engine never answers "certified" unless every channel passed Eq. (1) on
every piece of a partition of ``[0, 1]``.

**A certified lower bound on the clearance.** Let the true clearance of a channel be
``δ(s)``; the provider's ``d`` is a lower bound of it at the samples, and ``δ`` changes
no faster than the relevant point travels (a point that moves by ``x`` changes its
distance to anything by at most ``x``). On a piece ``[a, b]`` with travel bound ``ℓ``,
for every ``s`` in it ``δ(s) >= δ(a) - ℓ(a, s)`` and ``δ(s) >= δ(b) - ℓ(s, b)`` with
``ℓ(a, s) + ℓ(s, b) <= ℓ``, so

    δ(s) >= max(d_a - ℓ(a, s), d_b - (ℓ - ℓ(a, s))) >= (d_a + d_b - ℓ) / 2.

On a piece where Eq. (1) held this is more than the threshold ``t``; the minimum over
the pieces of a certified partition (and over the channels) is
``Certificate.clearance_lower_bound``, a bound for the whole motion — unlike
``min_sampled_clearance``, which only says what the samples saw.

The provider's contract, with the optional ``begin_segment`` and ``second_test``, is
stated once, in :class:`~dvc_pin.certifier.provider.Provider`.
"""

from __future__ import annotations

import enum
import warnings
from dataclasses import dataclass

import numpy as np

from dvc_pin.certifier.provider import Provider
from dvc_pin.errors import BadParameterError

__all__ = ["Certificate", "Outcome", "TreeNode", "Witness", "certify"]


class Outcome(str, enum.Enum):
    """How a certification ended."""

    CERTIFIED = "certified"
    ENDPOINT = "violated at an endpoint"
    VIOLATION = "violated"
    MARGIN = "within the threshold"
    GRAZING = "grazes within tolerance"
    CAP = "evaluation cap reached"


@dataclass(frozen=True)
class Witness:
    """Where a check failed: the segment parameter, configuration, channel and clearance."""

    s: float
    q: np.ndarray
    channel: int
    channel_name: str
    clearance: float


@dataclass(frozen=True)
class TreeNode:
    """One tested sub-segment ``[s_a, s_b]`` at bisection ``depth``.

    ``certified`` channels passed Eq. (1) there; ``tested`` were looked at.
    """

    s_a: float
    s_b: float
    depth: int
    tested: int
    certified: int


@dataclass(frozen=True)
class Certificate:
    """What :func:`certify` found.

    Attributes:
        certified: True only if every channel passed Eq. (1) on a partition of [0, 1].
        outcome: why it ended.
        evaluations: Eq. (1) tests, one per (sub-segment, channel): the paper's measure.
        samples: configurations the provider evaluated (each a kinematics call).
        min_sampled_clearance: the smallest clearance at the samples the bisection
            happened to evaluate, over all channels [m]. It is an *upper estimate* of the
            true minimum along the motion, not a certificate: the motion may come closer
            between samples.
        clearance_lower_bound: a certified lower bound on every channel's clearance at
            every ``s`` in [0, 1] [m] when ``certified`` (NaN otherwise). On a piece
            ``[a, b]`` where channel ``c`` passed Eq. (1), ``d_c(s) >= (d_c(a) + d_c(b) -
            ℓ_c(a, b)) / 2`` (see :func:`certify`); the minimum over the partition's
            pieces and the channels bounds the whole motion. A piece closed by the
            provider's second test contributes the threshold it proved.
        witness: where it failed (None when certified; for the cap, the sample of
            smallest clearance on the segment being split).
        max_depth: deepest bisection level reached.
        tree: the tested sub-segments, when ``record=True``.
        second_tests: tests by the provider's second test (``second_test=True``), one
            per (sub-segment, channel) Eq. (1) left open; 0 otherwise.
        second_certified: how many of those closed their channel on their piece.
    """

    certified: bool
    outcome: Outcome
    evaluations: int
    samples: int
    min_sampled_clearance: float
    witness: Witness | None
    max_depth: int
    tree: tuple[TreeNode, ...] | None = None
    second_tests: int = 0
    second_certified: int = 0
    clearance_lower_bound: float = float("nan")

    @property
    def min_clearance(self) -> float:
        """Deprecated alias of :attr:`min_sampled_clearance` (a sampled value, not a bound)."""
        warnings.warn(
            "Certificate.min_clearance is the smallest *sampled* clearance; use "
            "min_sampled_clearance (or clearance_lower_bound for a certified bound)",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.min_sampled_clearance


def _failure_outcome(clearance: float, threshold: float) -> Outcome:
    if clearance <= 0.0:
        return Outcome.VIOLATION
    if clearance <= threshold:
        return Outcome.MARGIN
    return Outcome.GRAZING


def certify(
    provider: Provider,
    q_a: np.ndarray,
    q_b: np.ndarray,
    *,
    threshold: float = 0.0,
    tolerance: float = 1e-6,
    max_evaluations: int = 1_000_000,
    channels: np.ndarray | None = None,
    record: bool = False,
    second_test: bool = False,
) -> Certificate:
    """Certify the linear segment ``q(s) = q_a + s (q_b - q_a)``, ``s`` in [0, 1].

    Args:
        provider: the clearance and bound model (see :class:`Provider`).
        q_a: the segment's start (already validated by the caller).
        q_b: the segment's end.
        threshold: clearance every channel must keep (padding, margin) [m].
        tolerance: a sample with clearance ``<= threshold + tolerance`` fails the check;
            this is what makes the recursion end near a grazing contact. Must be > 0.
        max_evaluations: the cap on Eq. (1) tests; reaching it returns not certified.
        channels: indices of the channels to check (default: all).
        record: keep the tested sub-segments in ``Certificate.tree``.
        second_test: also try the provider's ``second_test`` on channels Eq. (1)
            leaves open (see the module's docstring); the provider must have one.

    Returns:
        A :class:`Certificate`.
    """
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise BadParameterError(f"tolerance must be a positive number [m], got {tolerance!r}")
    if not (np.isfinite(threshold) and threshold >= 0):
        raise BadParameterError(f"threshold must be a non-negative number [m], got {threshold!r}")
    if int(max_evaluations) < 1:
        raise BadParameterError(f"max_evaluations must be at least 1, got {max_evaluations!r}")
    if not isinstance(provider, Provider):
        raise BadParameterError(
            f"provider must be a dvc_pin.certifier.Provider, not {type(provider).__name__}"
        )
    if second_test and not provider.has_second_test:
        raise BadParameterError(
            f"second_test=True needs a provider with a second test; "
            f"{type(provider).__name__} has none (has_second_test is False)"
        )
    extra_test = provider.second_test if second_test else None
    q_a = np.asarray(q_a, dtype=float)
    q_b = np.asarray(q_b, dtype=float)
    dq = q_b - q_a
    if channels is None:
        channels = np.arange(provider.n_channels)
    channels = np.asarray(channels, dtype=np.intp)
    fail_level = threshold + tolerance
    two_t = 2.0 * threshold
    tree: list[TreeNode] | None = [] if record else None
    samples = 0
    evaluations = 0
    max_depth = 0
    min_clearance = np.inf
    second_tests = 0
    second_certified = 0
    lower_bound = np.inf

    def failed(s: float, q: np.ndarray, chans: np.ndarray, d: np.ndarray, outcome=None) -> Certificate:
        k = int(np.argmin(d))
        channel = int(chans[k])
        return Certificate(
            certified=False,
            outcome=outcome or _failure_outcome(float(d[k]), threshold),
            evaluations=evaluations,
            samples=samples,
            min_sampled_clearance=float(min(min_clearance, d[k])),
            witness=Witness(float(s), q.copy(), channel, provider.channel_name(channel), float(d[k])),
            max_depth=max_depth,
            tree=tuple(tree) if tree is not None else None,
            second_tests=second_tests,
            second_certified=second_certified,
        )

    if channels.size == 0:
        return Certificate(True, Outcome.CERTIFIED, 0, 0, np.inf, None, 0, () if record else None,
                           clearance_lower_bound=np.inf)

    evaluate = provider.evaluate
    bound = provider.bound
    provider.begin_segment(q_a, q_b)
    d_a, pay_a = evaluate(q_a, channels, 0.0)
    d_b, pay_b = evaluate(q_b, channels, 1.0)
    samples = 2
    d_a = np.asarray(d_a, dtype=float)
    d_b = np.asarray(d_b, dtype=float)
    min_clearance = float(min(d_a.min(), d_b.min()))
    for s, q, d in ((0.0, q_a, d_a), (1.0, q_b, d_b)):
        if (d <= fail_level).any():
            return failed(s, q, channels, d, Outcome.ENDPOINT)

    # Each entry: s_a, s_b, q_a, q_b, payloads, the channels still open and their
    # clearances at both ends, depth. (Hot loop: plain locals, no per-piece closures,
    # and no masking when every channel stays open.)
    count_nonzero = np.count_nonzero
    min_reduce = np.minimum.reduce
    asarray = np.asarray
    stack = [(0.0, 1.0, q_a, q_b, pay_a, pay_b, channels, d_a, d_b, 0)]
    pop = stack.pop
    push = stack.append
    while stack:
        s0, s1, qa, qb, pa, pb, chans, da, db, depth = pop()
        if depth > max_depth:
            max_depth = depth
        ell = asarray(bound(qa, pa, qb, pb, chans), dtype=float)
        n_chans = chans.size
        evaluations += n_chans
        slack = da + db
        if two_t:
            slack -= two_t
        slack -= ell
        closed = slack > 0.0
        n_open = n_chans - count_nonzero(closed)
        # Clearance lower bound of the channels Eq. (1) closes here: (d_a + d_b - ℓ)/2.
        if n_open == 0:
            low = 0.5 * float(min_reduce(slack)) + threshold
            if low < lower_bound:
                lower_bound = low
        elif n_open != n_chans:
            low = 0.5 * float(min_reduce(slack[closed])) + threshold
            if low < lower_bound:
                lower_bound = low
        open_mask = None
        if n_open and extra_test is not None:
            open_mask = ~closed
            idx = np.flatnonzero(open_mask)
            closed = np.asarray(extra_test(qa, pa, qb, pb, chans[idx], threshold), dtype=bool)
            second_tests += idx.size
            n_closed = int(closed.sum())
            if n_closed:
                second_certified += n_closed
                open_mask[idx[closed]] = False
                n_open -= n_closed
                low = max(0.5 * float(slack[idx[closed]].min()) + threshold, threshold)
                if low < lower_bound:
                    lower_bound = low
        if tree is not None:
            tree.append(TreeNode(s0, s1, depth, int(n_chans), int(n_chans - n_open)))
        if n_open == 0:
            continue
        if n_open != n_chans:
            if open_mask is None:
                open_mask = ~closed
            chans = chans[open_mask]
            da = da[open_mask]
            db = db[open_mask]
        s_mid = 0.5 * (s0 + s1)
        if evaluations >= max_evaluations or not (s0 < s_mid < s1):
            # Report the end of this piece that is closest to failing.
            if da.min() <= db.min():
                return failed(s0, qa, chans, da, Outcome.CAP)
            return failed(s1, qb, chans, db, Outcome.CAP)
        q_mid = q_a + s_mid * dq
        d_mid, p_mid = evaluate(q_mid, chans, s_mid)
        samples += 1
        d_mid = asarray(d_mid, dtype=float)
        lowest = min(d_mid.tolist())
        if lowest < min_clearance:
            min_clearance = lowest
        if lowest <= fail_level:
            max_depth = max(max_depth, depth + 1)
            return failed(s_mid, q_mid, chans, d_mid)
        # Push the right half first so the left half (earlier in s) is examined first.
        push((s_mid, s1, q_mid, qb, p_mid, pb, chans, d_mid, db, depth + 1))
        push((s0, s_mid, qa, q_mid, pa, p_mid, chans, da, d_mid, depth + 1))

    return Certificate(
        certified=True,
        outcome=Outcome.CERTIFIED,
        evaluations=evaluations,
        samples=samples,
        min_sampled_clearance=float(min_clearance),
        witness=None,
        max_depth=max_depth,
        tree=tuple(tree) if tree is not None else None,
        second_tests=second_tests,
        second_certified=second_certified,
        clearance_lower_bound=float(lower_bound),
    )
