"""Figures of visibility checks: the target's image trajectory, its clearance, the bisection.

Each function draws on the Axes it is given (or on a new figure's), returns the Axes,
and touches no pyplot state except to create that figure. Matplotlib is imported only
when a function is called, so importing :mod:`dvc_pin` never needs it; without a
display matplotlib falls back to its Agg backend.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dvc_pin.camera import PinholeCamera
from dvc_pin.certifier import Certificate
from dvc_pin.errors import BadParameterError, MissingPackageError

__all__ = [
    "find_exits",
    "plot_bisection_tree",
    "plot_clearance",
    "plot_image_trajectory",
    "plot_sight_clearance",
]


def _axes(ax: Any) -> Any:
    """``ax``, or the Axes of a new figure (pyplot's, so that notebooks show it)."""
    if ax is not None:
        return ax
    try:
        import matplotlib.pyplot as plt
    except ImportError:  # pragma: no cover - a declared dependency
        raise MissingPackageError("matplotlib", "to draw figures") from None
    fig = plt.figure(figsize=(6.4, 4.8))
    return fig.add_subplot(1, 1, 1)


def find_exits(points_px: np.ndarray, camera: PinholeCamera) -> np.ndarray:
    """``(k, 2)`` points of a sampled image trajectory where it crosses the image border.

    A crossing is a pair of consecutive samples, one inside the (margin-shrunk) image and
    one outside (or behind the camera); the point reported is the inside one's
    interpolation to the border along the chord (for an exit or a re-entry alike).
    """
    pts = np.asarray(points_px, dtype=float)
    x0, x1, y0, y1 = camera.image_bounds
    with np.errstate(invalid="ignore"):
        inside = (pts[:, 0] >= x0) & (pts[:, 0] <= x1) & (pts[:, 1] >= y0) & (pts[:, 1] <= y1)
    out = []
    for i in np.flatnonzero(inside[:-1] != inside[1:]):
        a, b = pts[i], pts[i + 1]
        if not np.isfinite(b).all():
            out.append(a)
            continue
        if not np.isfinite(a).all():
            out.append(b)
            continue
        lo, hi = (a, b) if inside[i] else (b, a)
        t_lo, t_hi = 0.0, 1.0
        for _ in range(40):  # the border along the chord, by bisection
            t = 0.5 * (t_lo + t_hi)
            p = lo + t * (hi - lo)
            if x0 <= p[0] <= x1 and y0 <= p[1] <= y1:
                t_lo = t
            else:
                t_hi = t
        out.append(lo + t_lo * (hi - lo))
    return np.array(out).reshape(-1, 2)


def plot_image_trajectory(
    points_px: Any,
    camera: PinholeCamera,
    ax: Any = None,
    *,
    exits: Any = None,
    title: str | None = None,
) -> Any:
    """The target's trajectory in the image (the paper's Fig. 4, 6 and 7).

    Args:
        points_px: ``(n, 2)`` image points ``(x_i, y_i)`` [px] along the motion
            (e.g. :meth:`VisibilityChecker.image_trajectory`); NaN rows (behind the
            camera) break the line.
        camera: draws the image border (and the margin, when set).
        ax: the Axes to draw on; a new figure's when None.
        exits: ``(k, 2)`` points to mark as exits/re-entries; None finds the border
            crossings of ``points_px`` (:func:`find_exits`); an empty array marks none.
        title: the Axes' title.

    Returns:
        The Axes. Image axes: ``x_i`` to the right, ``y_i`` up, equal scale.
    """
    pts = np.asarray(points_px, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 1:
        raise BadParameterError(f"points_px must have shape (n, 2), got {pts.shape}")
    ax = _axes(ax)
    (xr0, xr1), (yr0, yr1) = camera.x_range, camera.y_range
    ax.add_patch(_rectangle(xr0, yr0, xr1 - xr0, yr1 - yr0, fill=False, lw=1.5, ec="black",
                            label="image border"))
    if camera.margin_px > 0:
        x0, x1, y0, y1 = camera.image_bounds
        ax.add_patch(_rectangle(x0, y0, x1 - x0, y1 - y0, fill=False, lw=1.0, ec="grey",
                                ls="--", label=f"margin {camera.margin_px:g} px"))
    ox, oy = camera.principal_point
    ax.plot([ox], [oy], marker="+", color="grey", ms=10, ls="none")
    ax.plot(pts[:, 0], pts[:, 1], color="tab:blue", lw=1.5, label="target")
    finite = np.flatnonzero(np.isfinite(pts).all(axis=1))
    if finite.size:
        first, last = pts[finite[0]], pts[finite[-1]]
        ax.plot(*first, marker="o", color="tab:green", ls="none", label="start")
        ax.plot(*last, marker="s", color="tab:purple", ls="none", label="end")
    marks = find_exits(pts, camera) if exits is None else np.asarray(exits, dtype=float).reshape(-1, 2)
    if len(marks):
        ax.plot(marks[:, 0], marks[:, 1], marker="x", color="tab:red", ms=9, mew=2, ls="none",
                label="leaves / re-enters")
    span_x = [xr0, xr1, *pts[finite, 0]] if finite.size else [xr0, xr1]
    span_y = [yr0, yr1, *pts[finite, 1]] if finite.size else [yr0, yr1]
    pad = 0.06 * max(xr1 - xr0, yr1 - yr0)
    ax.set_xlim(min(span_x) - pad, max(span_x) + pad)
    ax.set_ylim(min(span_y) - pad, max(span_y) + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x_i [px]")
    ax.set_ylabel("y_i [px]")
    ax.grid(True, lw=0.3, alpha=0.6)
    ax.legend(loc="best", fontsize="small", framealpha=0.85)  # inside: safe in a grid of Axes
    if title:
        ax.set_title(title)
    return ax


def _rectangle(x: float, y: float, w: float, h: float, **kw: Any) -> Any:
    from matplotlib.patches import Rectangle

    return Rectangle((x, y), w, h, **kw)


def _clearance_mm(s: Any, clearance: Any) -> tuple[np.ndarray, np.ndarray]:
    """``s`` and the clearances in millimetres, checked to be 1-D of one length."""
    s = np.asarray(s, dtype=float)
    d_mm = 1e3 * np.asarray(clearance, dtype=float)
    if s.shape != d_mm.shape or s.ndim != 1:
        raise BadParameterError(f"s and clearance must be 1-D of one length, got {s.shape}, {d_mm.shape}")
    return s, d_mm


def _finish(ax: Any, xlabel: str, ylabel: str, title: str | None) -> Any:
    """Label, grid and legend a clearance plot; returns ``ax``."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, lw=0.3, alpha=0.6)
    ax.legend(loc="best", fontsize="small")
    if title:
        ax.set_title(title)
    return ax


def plot_clearance(
    s: Any,
    clearance: Any,
    ax: Any = None,
    *,
    tolerance: float | None = None,
    title: str | None = None,
) -> Any:
    """The clearance ``d(s)`` along the motion, in millimetres.

    Args:
        s: ``(n,)`` segment parameters in [0, 1].
        clearance: ``(n,)`` clearances [m] (e.g. ``camera.frustum.clearance`` of the
            target in the camera frame); ``<= 0`` is out of view, shaded red.
        ax: the Axes to draw on; a new figure's when None.
        tolerance: draw the check's tolerance [m] as a dotted line.
        title: the Axes' title.

    Returns:
        The Axes.
    """
    s, d_mm = _clearance_mm(s, clearance)
    ax = _axes(ax)
    ax.plot(s, d_mm, color="tab:blue", lw=1.5, label="clearance d")
    ax.axhline(0.0, color="black", lw=1.0)
    ax.fill_between(s, d_mm, 0.0, where=d_mm <= 0, color="tab:red", alpha=0.3, interpolate=True,
                    label="out of view")
    if tolerance is not None:
        ax.axhline(1e3 * tolerance, color="grey", ls=":", lw=1.0, label="tolerance")
    ax.set_xlim(float(s.min()), float(s.max()))
    return _finish(ax, "s (segment parameter)", "clearance d [mm]", title)


def plot_sight_clearance(
    s: Any, clearance: Any, ax: Any = None, *, label: str = "sight line", occluders: Any = None,
    title: str | None = None,
) -> Any:
    """The line of sight's clearance along a path, in millimetres (one curve per call).

    Args:
        s: ``(n,)`` path parameters (segment ``i`` spans ``[i, i + 1]``).
        clearance: ``(n,)`` the sight segment's distance to its nearest occluder [m]
            (e.g. :func:`dvc_pin.viz.sight.sight_profile`); ``<= 0`` is blocked, shaded red.
        ax: the Axes to draw on; a new figure's when None.
        label: the curve's legend entry.
        occluders: ``(n,)`` names of the nearest occluder (or None); the blocking ones are
            named in the legend.
        title: the Axes' title.

    Returns:
        The Axes.
    """
    s, d_mm = _clearance_mm(s, clearance)
    blocked = d_mm <= 0
    if occluders is not None and blocked.any():
        names = sorted({str(occluders[i]) for i in np.flatnonzero(blocked) if occluders[i] is not None})
        label = f"{label} (blocked by {', '.join(names)})" if names else label
    ax = _axes(ax)
    line = ax.plot(s, d_mm, lw=1.5, label=label)[0]
    ax.axhline(0.0, color="black", lw=1.0)
    if blocked.any():
        ax.fill_between(s, d_mm, 0.0, where=blocked, color="tab:red", alpha=0.3, interpolate=True)
    line.set_gid("sight-clearance")
    return _finish(ax, "s (path parameter: segment i spans [i, i+1])", "sight-line clearance [mm]", title)


def plot_bisection_tree(certificate: Certificate, ax: Any = None, *, title: str | None = None) -> Any:
    """The sub-segments the bisection tested, one row per depth.

    Green: every channel passed Eq. (1) there (a leaf); orange: split further; a red
    cross marks the witness of a failed check.

    Args:
        certificate: a :class:`~dvc_pin.certifier.Certificate` recorded with
            ``record=True`` (e.g. ``checker.check(..., record=True).certificate``).
        ax: the Axes to draw on; a new figure's when None.
        title: the Axes' title.

    Returns:
        The Axes.
    """
    if not isinstance(certificate, Certificate) or certificate.tree is None:
        raise BadParameterError(
            "plot_bisection_tree needs a Certificate recorded with record=True "
            "(e.g. checker.check(q_a, q_b, target, record=True).certificate)"
        )
    ax = _axes(ax)
    from matplotlib.collections import PolyCollection

    polys, colours = [], []
    for node in certificate.tree:
        y = node.depth
        polys.append([(node.s_a, y - 0.4), (node.s_b, y - 0.4), (node.s_b, y + 0.4), (node.s_a, y + 0.4)])
        colours.append("tab:green" if node.certified == node.tested else "tab:orange")
    if polys:
        ax.add_collection(PolyCollection(polys, facecolors=colours, edgecolors="white", linewidths=0.3))
    depth = max((n.depth for n in certificate.tree), default=0)
    if certificate.witness is not None:
        s_w = certificate.witness.s
        # the failing sample is the midpoint of the piece being split (one row below it);
        # an endpoint or cap witness sits on the row of its piece
        rows = [n.depth + 1 for n in certificate.tree if 0.5 * (n.s_a + n.s_b) == s_w]
        if not rows:
            rows = [n.depth for n in certificate.tree if n.s_a <= s_w <= n.s_b] or [0]
        row = rows[-1]
        ax.plot([s_w], [row], marker="x", color="tab:red", ms=10, mew=2, ls="none")
        depth = max(depth, row)
    ax.set_xlim(0.0, 1.0)
    ax.set_ylim(depth + 0.8, -0.8)
    ax.set_xlabel(
        f"s (segment parameter)\n{certificate.evaluations} Eq. (1) tests, "
        f"{certificate.outcome.value}; green: closed, orange: split, x: failing sample"
    )
    ax.set_ylabel("bisection depth")
    if title:
        ax.set_title(title)
    return ax
