"""Many segments certified at once: the engine's bisection, level by level.

The per-segment check (:func:`~dvc_pin.certifier.certify`, :mod:`dvc_pin.collision.
bounds`) spends most of its time in small numpy calls made once per piece.
:func:`check_batch` runs the same bisection *level-synchronously*: every (segment,
piece, pair) *item* open at one depth gets its ℓ, Eq. (1) slack and verdict in a few
array operations over all items; per sample stay only one midpoint per (segment, piece)
with open pairs and its pairs' distance lower bounds (``checker.pair_distances.at`` or
``at_many``, the per-segment check's own: :mod:`~.distances`, :mod:`~.mesh_bounds`).

**The same numbers.** On a piece of share ``w`` of a segment, an item's ℓ is ``w``
times the segment's config-independent ℓ (``min(C_1 |Δq|, C_2 |Δq|)``,
:mod:`~.pair_travel`); with ``bound="tight"``, for the items where that fails Eq. (1)
(and, with ``try_tight``, nearly passes), the smaller of it and the segment bound of
:meth:`TightProvider._tight_on_piece <dvc_pin.collision.bounds.TightProvider>`: the
envelope ``E(s) = min(A + T s, B − T s)`` of the radii ``D`` at the segment's ends (one
batched :meth:`~dvc_pin.travel.body.MotionBounds.radii_of` for the ends without radii),
the tent integral with slopes ``w T``, capped by ``r_j``, summed with weights ``w
|Δq_j|`` over each direction's joints. The elementwise operations are the provider's, in
its order; the sums over the joints are one product (ordered otherwise): ℓ to ~1e-16.

**Soundness.** A segment is answered certified only when no item of it is left open:
each piece's two halves partition it, an item is a pair still open on its piece, and a
pair is dropped from a piece only where it passed Eq. (1) — which proves it cannot be
violated there (:mod:`dvc_pin.certifier.engine`) — so every pair passed Eq. (1) on
every piece of a partition of ``[0, 1]``. The clearances at the ends and midpoints are
lower bounds (the checker's own), and a segment with an end or a midpoint at or below
``padding + tolerance`` is not certified. The clearance lower bound is the minimum
over the closed items of ``(d_a + d_b − ℓ) / 2`` (derived in the engine's module).

**The same verdicts and counts** (``skip=False``). Which pieces the bisection makes
depends only on the tests of the pieces above, and a test only on its piece's ``d_a``,
``d_b`` and ℓ: for a segment the engine certifies, the engine (depth first) and the
batch (breadth first) make the same tree, hence the same Eq. (1) tests, the same
distance queries (all pairs at both ends, remembered or not, as ``CollisionResult.
distance_queries`` counts them, plus each midpoint's open pairs) and clearance bound.
A segment with a failing sample is not certified by either; the counts then differ
(the engine stops at its first failing sample, the batch after the level holding one).
The cap: a segment is handed to ``checker.check`` (so its answer is exactly the
engine's) when its Eq. (1) tests reach ``max_evaluations`` while pieces are still open
or by its end, or when a midpoint is not strictly inside its piece (float resolution).
When the batch certifies with ``E < max_evaluations`` tests, the engine's running count
never reached the cap.

**Cheap bounds in place of coal** (``skip=True``, default from :data:`SKIP_FROM`
segments), at the midpoints of pieces fewer than :data:`CHEAP_DEPTH` halvings deep
(deeper, a level holds few items, and the bounds' fixed cost of ~60 array operations a
level outweighs the coal queries they save; the depth, not the count, so that a
segment's figures do not depend on the segments beside it). There, a primitive pair's
cheap clearance ``c`` (at most the checker's ``d``: :mod:`~.primitive_bounds`) replaces
coal's where ``c > padding + tolerance``; coal is asked for the other open pairs. Every
Eq. (1) test still uses lower bounds of the distances at its piece's ends, all the
engine's proof needs: the certificate is sound. Against the engine: a test passes only
if it passes with the larger ``d`` (``room`` grows with ``d``; the tight ℓ is tried
wherever it was, ``room > try_tight · ℓ`` holding still), so every piece the engine
splits the batch splits too: its tree holds the engine's, with every midpoint the engine
samples. A sample the engine fails (``d ≤ padding + tolerance``) has ``c ≤ d``, so the
batch asks coal there and fails it too. So the engine's refusals are the batch's; a
segment the engine certifies the batch certifies, unless an extra sample has coal's
clearance within ``tolerance`` of the padding (the engine proved the distance above
it): refused, or the cap is reached (``check`` answers). On 2000 bin edges: Eq. (1) tests
1.049 times the engine's, coal queries at midpoints 2.1 an edge (engine: 124.3).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from dvc_pin._blas import thin_matmul
from dvc_pin.collision.cache import EndpointEntry
from dvc_pin.collision.primitive_bounds import primitive_bounds
from dvc_pin.errors import BadParameterError

if TYPE_CHECKING:
    from dvc_pin.collision.checker import CollisionChecker

__all__ = ["BATCH_BOUNDS", "CHEAP_DEPTH", "check_batch"]

BATCH_BOUNDS = ("tight", "independent")
"""The bound choices :func:`check_batch` certifies level by level (others: one by one)."""

_OPEN, _FAILED, _FALLBACK = 0, 1, 2
SKIP_FROM = 32  # below, coal only (ms/edge cheap/coal: .80/.65 at 16, .52/.52 at 32, .35/.46 at 64)
CHEAP_DEPTH = 6  # pieces this deep ask coal (bin edges: 2-14 % less CPU an edge than cheap at every depth)


def check_batch(checker: CollisionChecker, q_a: Any, q_b: Any, *, skip: bool | None = None) -> np.ndarray:
    """Certify the segments ``q_a[i] → q_b[i]`` with ``checker``, all at once (see the module).

    Args:
        checker: the collision checker; with a bound outside :data:`BATCH_BOUNDS`, or a
            ``check`` of its own (a subclass's or the instance's), each segment is checked
            by ``checker.check``.
        q_a: ``(B, nq)`` the segments' starts, within the joint limits.
        q_b: ``(B, nq)`` their ends.
        skip: use the cheap bounds of primitive pairs in place of coal queries at
            midpoints (see the module); False asks coal for every open pair at every
            midpoint; None (default): use them when the batch holds at least
            :data:`SKIP_FROM` segments.

    Returns:
        ``(B, 4)`` rows: collision-free as 0/1, Eq. (1) tests, distance queries, and the
        certified clearance lower bound [m] (NaN unless collision-free); see the module.

    Raises:
        BadParameterError: ``q_a`` and ``q_b`` hold different numbers of configurations.
        ConfigurationError: a configuration of the wrong shape, not finite, or outside
            the joint limits.
    """
    from dvc_pin.collision.checker import CollisionChecker

    robot = checker.robot
    if len(q_a) != len(q_b):
        raise BadParameterError(f"q_a and q_b must hold as many configurations: {len(q_a)} and {len(q_b)}")
    qa, qb = _checked(robot, q_a, "q_a"), _checked(robot, q_b, "q_b")
    # a check of its own (a subclass's, or one set on the instance) is called per segment
    plain = getattr(checker.check, "__func__", None) is CollisionChecker.check
    if not plain or checker.bound not in BATCH_BOUNDS or checker.n_channels == 0 or not len(qa):
        return _one_by_one(checker, qa, qb, np.arange(len(qa)), np.empty((len(qa), 4)))
    return _Batch(checker, qa, qb, len(qa) >= SKIP_FROM if skip is None else skip).run()


def _checked(robot, qs: Any, name: str) -> np.ndarray:
    """``qs`` as a ``(B, nq)`` float array within the joint limits (else ``check_q``'s error)."""
    try:
        arr = np.array(qs, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is not None and arr.ndim == 2 and arr.shape[1] == robot.nq:
        lower, upper = robot.model.lowerPositionLimit - 1e-9, robot.model.upperPositionLimit + 1e-9
        if np.isfinite(arr).all() and (arr >= lower).all() and (arr <= upper).all():
            return arr
    if arr is not None and arr.shape == (0,):
        return np.empty((0, robot.nq))
    return np.array([robot.check_q(q, within_limits=True, name=f"{name}[{i}]") for i, q in enumerate(qs)])


def _one_by_one(checker, qa: np.ndarray, qb: np.ndarray, which: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``rows[i]`` from ``checker.check`` for each ``i`` in ``which``."""
    for i in which.tolist():
        result = checker.check(qa[i], qb[i])
        rows[i] = (bool(result.collision_free), result.evaluations, result.distance_queries,
                   result.certificate.clearance_lower_bound)
    return rows


class _Batch:
    """One batch's state: the segments' constants, counters and the open items of a level."""

    def __init__(self, checker: CollisionChecker, qa: np.ndarray, qb: np.ndarray, skip: bool = True):
        self.checker = checker
        self.qa, self.qb = qa, qb
        self.dq = qb - qa
        travel = checker.pair_travel
        bounds = travel.bounds
        self.P = P = checker.n_channels
        self.B = B = len(qa)
        self.model, self.geometry_model = checker.model, checker.geometry_model
        self.data, self.geometry_data = checker._scratch()
        self.at = checker.pair_distances.at
        self.cache = checker.endpoint_cache
        self.all_channels = checker._all_channels
        self.padding = checker.padding
        self.fail_level = checker.padding + checker.tolerance
        self.tight = checker.bound == "tight"
        self.try_tight = checker.try_tight
        self.max_evaluations = checker.max_evaluations
        self.cheap = primitive_bounds(checker) if skip else None
        self.steps = steps = np.abs(self.dq)[:, bounds.idx_q]  # (B, n) |Δq_j|
        ell = steps @ travel.independent_1.T
        if travel.has_self:
            ell = np.minimum(ell, steps @ travel.independent_2.T)
        self.root_ell = ell  # (B, P) config-independent ℓ of each whole segment
        self.has_self = travel.has_self
        self.state = np.full(B, _OPEN, dtype=np.int8)
        self.evaluations = np.zeros(B, dtype=np.int64)
        self.queries = np.full(B, 2 * P, dtype=np.int64)
        self.lower = np.full(B, np.inf)
        if self.tight:
            G, n = bounds.r_independent.shape
            self.bounds = bounds
            self.n = n
            self.dir_1, self.dir_2 = travel.directions[:, 0], travel.directions[:, 1]
            self.flat_directions = travel.flat_directions
            self.r_flat = bounds.r_independent.ravel()
            self.prismatic_flat = travel.prismatic[travel.flat_joint]
            self.any_prismatic = travel.any_prismatic
            self.slope = steps @ bounds.slope_matrix.reshape(G * n, n).T  # (B, G n) the slopes T
            self.line_a = np.empty((B, G * n))
            self.line_b = np.empty((B, G * n))
            self.has_lines = np.zeros(B, dtype=bool)

    # ------------------------------------------------------------------ ends
    def _ends(self) -> None:
        """Every pair's distance at each distinct end (remembered ones reused); failing ends."""
        index: dict[bytes, int] = {}
        ends = np.empty(2 * self.B, dtype=np.intp)
        self.entries: list[EndpointEntry] = []
        self.configs: list[np.ndarray] = []
        entries, configs = self.entries, self.configs
        get, add, at = self.cache.get, self.cache.add, self.at
        for k in range(self.B):
            for j, q in ((2 * k, self.qa[k]), (2 * k + 1, self.qb[k])):
                key = q.tobytes()
                u = index.get(key)
                if u is None:
                    u = index[key] = len(entries)
                    entry = get(key)
                    if entry is None:
                        d = at(self.model, self.data, self.geometry_model, self.geometry_data, q,
                               self.all_channels)
                        entry = add(key, d)
                    entries.append(entry)
                    configs.append(q)
                ends[j] = u
        self.end_a, self.end_b = ends[0::2], ends[1::2]
        self.end_d = end_d = np.array([e.distances for e in entries])  # (U, P)
        bad = np.any(end_d <= self.fail_level, axis=1)
        self.state[bad[self.end_a] | bad[self.end_b]] = _FAILED

    def _lines(self, seg: np.ndarray) -> None:
        """The envelope's lines ``A``, ``B`` of segments ``seg`` (their ends' radii, batched)."""
        missing = ~self.has_lines[seg]
        if not missing.any():
            return
        seg = np.unique(seg[missing])
        entries = self.entries
        ends = np.unique(np.concatenate([self.end_a[seg], self.end_b[seg]]))
        missing = [u for u in ends.tolist() if entries[u].radii is None]
        if missing:
            model, data, H = self.model, self.data, []
            for u in missing:
                pin.forwardKinematics(model, data, self.configs[u])
                H.append([M.homogeneous for M in data.oMi])
            for u, D in zip(missing, self.bounds.radii_of(np.array(H)), strict=True):
                entries[u].radii = D
        D_a = np.array([entries[u].radii.ravel() for u in self.end_a[seg].tolist()])
        D_b = np.array([entries[u].radii.ravel() for u in self.end_b[seg].tolist()])
        slope = self.slope[seg]
        self.line_a[seg] = D_a + slope * 1e-9 + 1e-10
        self.line_b[seg] = D_b + slope * (1.0 + 1e-9) + 1e-10
        self.has_lines[seg] = True

    # ------------------------------------------------------------------ bound
    def _tighten(self, ell, need, it_piece, it_ch, w, pc_seg, pc_s0, pc_s1) -> None:
        """``ell`` of the ``need`` items lowered to the tight segment bound where smaller (in place)."""
        ni = np.flatnonzero(need)
        item_piece = it_piece[ni]
        first = np.empty(ni.size, dtype=bool)
        first[0] = True
        np.not_equal(item_piece[1:], item_piece[:-1], out=first[1:])
        pieces = item_piece[first]
        row = np.cumsum(first) - 1
        seg = pc_seg[pieces]
        self._lines(seg)
        A, B, T = self.line_a[seg], self.line_b[seg], self.slope[seg]
        s0, s1 = pc_s0[pieces][:, None], pc_s1[pieces][:, None]
        Ts = T * s0
        E_a = A + Ts
        np.minimum(E_a, B - Ts, out=E_a)
        Ts = T * s1
        E_b = A + Ts
        np.minimum(E_b, B - Ts, out=E_b)
        t = T * (s1 - s0)
        t += 1e-12
        h = E_b - E_a
        np.maximum(h, -t, out=h)
        np.minimum(h, t, out=h)
        h *= h
        np.subtract(t * t, h, out=h)
        h /= 4.0 * t
        radius = E_a + E_b
        radius *= 0.5
        radius += h
        np.minimum(radius, self.r_flat, out=radius)
        if self.any_prismatic:
            radius[:, self.prismatic_flat] = 1.0
        # each direction's sum over its joints (one geometry's n radii, masked), times w |Δq_j|
        radius = radius.reshape(pieces.size, -1, self.n)
        radius *= self.steps[seg][:, None, :]
        sums = thin_matmul(radius.reshape(pieces.size, -1), self.flat_directions)  # (pieces, directions)
        c = it_ch[ni]
        tight = sums[row, self.dir_1[c]]
        if self.has_self:
            np.minimum(tight, sums[row, self.dir_2[c]], out=tight)
        tight *= w[ni]
        ell[ni] = np.minimum(ell[ni], tight)

    def _slack(self, d_a, d_b, ell, where) -> np.ndarray:
        """Eq. (1)'s slack ``d_a + d_b − 2 padding − ℓ``, ℓ the engine's (the tight one where it tries it)."""
        room = d_a + d_b
        if self.padding:
            room -= 2.0 * self.padding
        if not self.tight:
            return room - ell
        need = ell >= room
        if self.try_tight:
            need &= room > self.try_tight * ell
        if need.any():
            ell = ell.copy()
            self._tighten(ell, need, *where)
        return room - ell

    def _ell(self, it_seg, it_ch, it_piece, pc_seg, pc_s0, pc_s1):
        """The items' config-independent ℓ, and their pieces' shares ``w`` of their segments."""
        w = (pc_s1 - pc_s0)[it_piece]
        return self.root_ell[it_seg, it_ch] * w, w

    # ------------------------------------------------------------------ run
    def run(self) -> np.ndarray:
        """The rows (see :func:`check_batch`)."""
        self._ends()
        P, state = self.P, self.state
        live = np.flatnonzero(state == _OPEN)
        it_seg = np.repeat(live, P)
        it_ch = np.tile(np.arange(P), live.size)
        it_piece = np.repeat(np.arange(live.size), P)
        it_da = self.end_d[self.end_a[it_seg], it_ch]
        it_db = self.end_d[self.end_b[it_seg], it_ch]
        pc_seg, pc_s0, pc_s1 = live, np.zeros(live.size), np.ones(live.size)
        it_ell, it_w = self._ell(it_seg, it_ch, it_piece, pc_seg, pc_s0, pc_s1)
        depth = 0  # of the level's pieces: halvings from their segment
        while it_seg.size:
            slack = self._slack(it_da, it_db, it_ell, (it_piece, it_ch, it_w, pc_seg, pc_s0, pc_s1))
            closed = slack > 0.0
            self.evaluations += np.bincount(it_seg, minlength=self.B)
            np.minimum.at(self.lower, it_seg[closed], 0.5 * slack[closed] + self.padding)
            keep = ~closed
            if not keep.any():
                break
            # the cap, and float resolution: such segments go to the engine
            open_seg = np.zeros(self.B, dtype=bool)
            open_seg[it_seg[keep]] = True
            state[open_seg & (self.evaluations >= self.max_evaluations) & (state == _OPEN)] = _FALLBACK
            s_mid = 0.5 * (pc_s0 + pc_s1)
            open_piece = np.zeros(pc_seg.size, dtype=bool)
            open_piece[it_piece[keep]] = True
            worn = open_piece & ~((pc_s0 < s_mid) & (s_mid < pc_s1))
            state[pc_seg[worn]] = _FALLBACK
            keep &= state[it_seg] == _OPEN
            if not keep.any():
                break
            kp = it_piece[keep]
            first = np.empty(kp.size, dtype=bool)
            first[0] = True
            np.not_equal(kp[1:], kp[:-1], out=first[1:])
            starts = np.flatnonzero(first)
            pieces = kp[starts]
            counts = np.diff(np.append(starts, kp.size))
            seg, K = pc_seg[pieces], pieces.size
            rank = np.cumsum(first) - 1
            k_seg, k_ch = it_seg[keep], it_ch[keep]
            pc_seg = np.concatenate([seg, seg])
            pc_s0 = np.concatenate([pc_s0[pieces], s_mid[pieces]])
            pc_s1 = np.concatenate([s_mid[pieces], pc_s1[pieces]])
            ell, w = self._ell(np.concatenate([k_seg, k_seg]), np.concatenate([k_ch, k_ch]),
                               np.concatenate([rank, rank + K]), pc_seg, pc_s0, pc_s1)
            d_a, d_b = it_da[keep], it_db[keep]
            d_mid = self._samples(seg, k_ch, starts, counts, s_mid[pieces], depth)
            # children: the open items of segments still open, on both halves (their ℓ known)
            alive = np.flatnonzero(state[k_seg] == _OPEN)
            both = np.concatenate([alive, alive + k_seg.size])
            it_seg, it_ch = np.tile(k_seg[alive], 2), np.tile(k_ch[alive], 2)
            it_piece = np.concatenate([rank[alive], rank[alive] + K])
            it_da = np.concatenate([d_a[alive], d_mid[alive]])
            it_db = np.concatenate([d_mid[alive], d_b[alive]])
            it_ell, it_w = ell[both], w[both]
            depth += 1
        return self._rows()

    def _samples(self, seg, chans, starts, counts, s_mid, depth: int) -> np.ndarray:
        """Midpoint clearances: a cheap bound where above the failure level, else coal's.

        A failing one (coal's at or below ``padding + tolerance``) fails its segment.
        """
        Q = self.qa[seg] + s_mid[:, None] * self.dq[seg]
        piece = np.repeat(np.arange(seg.size), counts)
        out = np.full(chans.size, np.nan)
        ask = np.ones(chans.size, dtype=bool)
        if self.cheap is not None and depth < CHEAP_DEPTH:
            b = self.cheap.at(Q, piece, chans)
            sure = b > self.fail_level
            out[sure] = b[sure]
            ask[sure] = False
        asked = np.flatnonzero(ask)
        if asked.size == chans.size:  # every item asks coal
            lists, ends = chans.tolist(), (starts + counts).tolist()
            out = self._coal(Q, [lists[a:b] for a, b in zip(starts.tolist(), ends, strict=True)])
            np.add.at(self.queries, seg, counts)
        elif asked.size:
            n_asked = np.bincount(piece[asked], minlength=seg.size)
            with_asked = np.flatnonzero(n_asked)
            ends = np.cumsum(n_asked)[with_asked].tolist()
            lists = chans[asked].tolist()
            per_piece = [lists[b - k:b] for b, k in zip(ends, n_asked[with_asked].tolist(), strict=True)]
            out[asked] = self._coal(Q[with_asked], per_piece)
            np.add.at(self.queries, seg, n_asked)
        failed = seg[np.minimum.reduceat(out, starts) <= self.fail_level]
        self.state[failed] = _FAILED
        return out

    def _coal(self, Q, per_piece) -> np.ndarray:
        """The checker's clearances of ``per_piece[k]`` at ``Q[k]`` (one ``at_many`` if any)."""
        model, data, gm, gd = self.model, self.data, self.geometry_model, self.geometry_data
        if (at_many := getattr(self.checker.pair_distances, "at_many", None)) is not None:
            return at_many(model, data, gm, gd, Q, per_piece)
        return np.concatenate([self.at(model, data, gm, gd, q, np.array(c, dtype=np.intp))
                               for q, c in zip(Q, per_piece, strict=True)])

    def _rows(self) -> np.ndarray:
        """The rows; the capped segments checked again one by one."""
        state = self.state
        state[(state == _OPEN) & (self.evaluations >= self.max_evaluations)] = _FALLBACK
        free = state == _OPEN
        rows = np.column_stack([free, self.evaluations, self.queries, np.where(free, self.lower, np.nan)])
        return _one_by_one(self.checker, self.qa, self.qb, np.flatnonzero(state == _FALLBACK), rows)

