"""``dvc-pin paper``: reproduce the paper's visibility experiments (§V-A) and its figures.

Prints, for Experiments 1–3, our verdict beside the paper's, the Eq. (1) evaluations
with both bounds beside the paper's count, kinematics calls, the range of the target's
image coordinates and the time per check; writes Fig. 4/6/7-style PNGs (the image
trajectory with the border and exit points) and the bisection of each check into an
output folder, and names it.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from dvc_pin.camera import PinholeCamera
from dvc_pin.cli._output import output_file, output_folder
from dvc_pin.errors import BadParameterError
from dvc_pin.kinematics import Robot, load_robot
from dvc_pin.paper import PaperExperiment, paper_experiments
from dvc_pin.visibility import VisibilityChecker, VisibilityResult


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``paper`` subcommand."""
    parser = subparsers.add_parser(
        "paper", help="reproduce the paper's visibility experiments 1-3 and their figures"
    )
    parser.add_argument("--out", default="out/paper", help="folder for the PNGs (default: out/paper)")
    parser.add_argument("--no-figures", action="store_true", help="print the table only")
    parser.add_argument("--repeat", type=int, default=20,
                        help="checks per experiment for the timing (default: 20; best is shown)")
    parser.add_argument("--tolerance", type=float, default=1e-6,
                        help="clearance below which a sample counts as leaving [m] (default: 1e-6)")
    parser.add_argument("--view", action="store_true",
                        help="show an experiment in meshcat (a browser page) and wait for Enter")
    parser.add_argument("--html", default=None, metavar="OUT.html",
                        help="save the meshcat scene of an experiment as a self-contained page")
    parser.add_argument("--view-experiment", type=int, choices=(1, 2, 3), default=3,
                        help="the experiment --view/--html animates (default: 3)")
    parser.set_defaults(func=run)


def _best_time(checker: VisibilityChecker, exp: PaperExperiment, repeat: int) -> float:
    best = np.inf
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        checker.check(exp.q_start, exp.q_end, exp.target)
        best = min(best, time.perf_counter() - t0)
    return best


def _verdict(visible: bool) -> str:
    return "stays" if visible else "leaves"


def run(args: argparse.Namespace) -> int:
    """Run the experiments, print the table, write the figures."""
    out = output_folder(args.out)  # an existing file is refused before any work
    if args.html is not None:
        output_file(args.html, "--html")
    if args.repeat < 1:
        raise BadParameterError(f"--repeat must be at least 1, got {args.repeat}")
    robot = load_robot("irb6600")
    camera = PinholeCamera.paper()
    tight = VisibilityChecker(robot, camera, bound="tight", tolerance=args.tolerance)
    paper = VisibilityChecker(robot, camera, bound="paper", tolerance=args.tolerance)
    deriv = VisibilityChecker(robot, camera, bound="tight", tolerance=args.tolerance,
                              derivative_test=True)
    if not args.no_figures:
        out.mkdir(parents=True, exist_ok=True)
    print("Dynamic visibility checking, paper §V-A: IRB6600-225/2.55, camera = tool0, "
          "f = 500 px, 640x480 image (joint 6 negated, see dvc_pin.paper)")
    header = (f"{'experiment':<13}{'verdict':>8}{'paper':>8}{'tight':>7}{'Eq.4':>6}{'paper#':>8}"
              f"{'FK':>5}{'x_i min':>9}{'x_i max':>9}{'y_i min':>9}{'y_i max':>9}{'ms/check':>10}"
              f"{'+deriv':>9}")
    print(header)
    print("-" * len(header))
    written = []
    for k, exp in enumerate(paper_experiments(), start=1):
        rt = tight.check(exp.q_start, exp.q_end, exp.target, record=True)
        rp = paper.check(exp.q_start, exp.q_end, exp.target)
        rd = deriv.check(exp.q_start, exp.q_end, exp.target)
        traj = tight.image_trajectory(exp.q_start, exp.q_end, exp.target, n=2001)
        dt = _best_time(tight, exp, args.repeat)
        agree = "" if rt.visible == exp.paper_visible else "  (differs from the paper)"
        print(f"{exp.name:<13}{_verdict(rt.visible):>8}{_verdict(exp.paper_visible):>8}"
              f"{rt.evaluations:>7}{rp.evaluations:>6}{exp.paper_evaluations:>8}"
              f"{rt.kinematics_calls:>5}{np.nanmin(traj[:, 0]):>9.1f}{np.nanmax(traj[:, 0]):>9.1f}"
              f"{np.nanmin(traj[:, 1]):>9.1f}{np.nanmax(traj[:, 1]):>9.1f}{1e3 * dt:>10.2f}"
              f"{f'{rd.evaluations}+{rd.derivative_tests}':>9}{agree}")
        if not args.no_figures:
            written += _figures(out, k, exp, tight, rt, traj, camera)
    print("columns: tight / Eq.4 = Eq. (1) tests with bound='tight' / bound='paper'; paper# = the "
          "paper's count; FK = kinematics calls (tight); image coordinates in px along the motion; "
          "+deriv = Eq. (1) tests + derivative tests with derivative_test=True (tight)")
    if written:
        print(f"figures written to {out.resolve()}/: {', '.join(p.name for p in written)}")
    if getattr(args, "view", False) or getattr(args, "html", None):
        _meshcat(args, robot, camera, tight)
    return 0


def _figures(
    out: Path,
    k: int,
    exp: PaperExperiment,
    checker: VisibilityChecker,
    result: VisibilityResult,
    traj: np.ndarray,
    camera: PinholeCamera,
) -> list[Path]:
    from matplotlib.figure import Figure

    from dvc_pin.plots import plot_bisection_tree, plot_clearance, plot_image_trajectory

    verdict = "stays in view" if result.visible else "leaves the view"
    paths = []
    fig = Figure(figsize=(8.6, 5.4), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    plot_image_trajectory(
        traj, camera, ax,
        title=f"{exp.name} ({exp.figure}): target {tuple(float(x) for x in exp.target)} m, {verdict}",
    )
    x0, x1, y0, y1 = camera.image_bounds
    gaps = np.stack([traj[:, 0] - x0, x1 - traj[:, 0], traj[:, 1] - y0, y1 - traj[:, 1]], axis=1)
    i = int(np.nanargmin(np.nanmin(gaps, axis=1)))
    ax.plot(*traj[i], marker="D", color="tab:orange", ls="none",
            label=f"closest to the border\n({traj[i, 0]:.1f}, {traj[i, 1]:.1f}) px")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize="small")
    path = out / f"experiment_{k}_image.png"
    fig.savefig(path, dpi=120)
    paths.append(path)

    s = np.linspace(0.0, 1.0, 2001)
    qs = exp.q_start + s[:, None] * (exp.q_end - exp.q_start)
    d = camera.frustum.clearance(checker.target_in_camera_batch(qs, exp.target))
    fig = Figure(figsize=(7.0, 6.0), layout="constrained")
    ax_d, ax_t = fig.subplots(2, 1, sharex=True)
    plot_clearance(s, d, ax_d, title=f"{exp.name}: clearance to the frustum")
    plot_bisection_tree(result.certificate, ax_t, title="bisection (bound='tight')")
    path = out / f"experiment_{k}_bisection.png"
    fig.savefig(path, dpi=120)
    paths.append(path)
    return paths


def _meshcat(
    args: argparse.Namespace, robot: Robot, camera: PinholeCamera, checker: VisibilityChecker
) -> None:
    """``--view`` / ``--html``: the arm, frustum and target along one experiment, animated."""
    from dvc_pin.cli._present import present
    from dvc_pin.viz import Viewer

    exp = paper_experiments()[args.view_experiment - 1]
    result = checker.check(exp.q_start, exp.q_end, exp.target)
    viewer = Viewer(robot, camera=camera)
    try:
        viewer.show(exp.q_start)
        viewer.show_target(exp.target)
        viewer.show_frustum(depth=1.5)
        viewer.animate_path([exp.q_start, exp.q_end], visibility=[result], seconds_per_segment=4.0)
        viewer.frame_all()
        print(f"{exp.name}: {result.reason} (the sight line is red where the check failed)")
        present(viewer, view=args.view, html=args.html)
    finally:
        viewer.close()
