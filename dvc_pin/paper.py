"""The paper's visibility experiments (§V-A, Tables II and III) as data.

Robot: the bundled ``irb6600`` (IRB6600-225/2.55), camera frame = ``tool0`` (the
paper: "the coordinate frame of the camera coincides with the coordinate frame of the
end-effector"), camera :meth:`PinholeCamera.paper() <dvc_pin.camera.PinholeCamera.paper>`.
Targets are given in the paper in millimetres in the base frame; here in metres.

**Joint 6 is negated.** The paper's positive sense of joint 6 is opposite to the
URDF's (ROS-Industrial's) sense. Taken literally, the final configuration of Tables
II/III puts the target at y_i ≈ 251 px, outside the 480 px-high image, and Experiments
1 and 2 would both fail; with ``q_6`` negated the three outcomes come out exactly as
the paper reports (stays, stays with a closest approach of x_i = -319.5 px, leaves
and re-enters). This module is the one place that negation is applied:
:attr:`PaperExperiment.q_start`/``q_end`` are in the URDF's convention, and
``table_q_start``/``table_q_end`` keep the values as printed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["PAPER_JOINT_SIGN", "PaperExperiment", "paper_experiments"]

#: Multiply a configuration printed in the paper by this to get the URDF's convention.
PAPER_JOINT_SIGN = np.array([1.0, 1.0, 1.0, 1.0, 1.0, -1.0])


@dataclass(frozen=True, eq=False)
class PaperExperiment:
    """One experiment of §V-A.

    Attributes:
        name: "Experiment 1" … "Experiment 3".
        description: what the paper says happens.
        q_start, q_end: the segment's ends, URDF convention (joint 6 negated) [rad].
        target: the target in the base frame [m].
        paper_visible: the paper's verdict (True: the target stays in view).
        paper_evaluations: the paper's count of Eq. (1) tests (353, 3583, 86).
        table_q_start, table_q_end: the configurations as printed in Table II/III.
        figure: the paper's figure of the target's image trajectory.
    """

    name: str
    description: str
    q_start: np.ndarray
    q_end: np.ndarray
    target: np.ndarray
    paper_visible: bool
    paper_evaluations: int
    table_q_start: np.ndarray
    table_q_end: np.ndarray
    figure: str


def _frozen(values: Any) -> np.ndarray:
    arr = np.array(values, dtype=float)
    arr.setflags(write=False)
    return arr


def paper_experiments() -> list[PaperExperiment]:
    """Experiments 1–3 of §V-A (fresh objects on every call)."""
    table2 = ([-0.3927, -1.0472, 0.7854, -2.3562, -1.0472, 0.0],
              [0.3927, 1.0472, -0.7854, -1.5708, 1.0472, 0.3927])
    table3 = ([0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
              [0.3927, 1.0472, -0.7854, -1.5708, 1.0472, 0.392])
    specs = [
        ("Experiment 1", "the target remains within the field of view", table2,
         (3.0, 0.0, 1.5), True, 353, "Fig. 4"),
        ("Experiment 2", "the target almost leaves the field of view (x_i reaches -319.5 px)",
         table3, (3.0, 0.0, 1.2), True, 3583, "Fig. 6"),
        ("Experiment 3", "the target leaves and re-enters the field of view", table3,
         (3.0, 0.0, 1.5), False, 86, "Fig. 7"),
    ]
    out = []
    for name, description, (qi, qf), target, visible, evaluations, figure in specs:
        out.append(
            PaperExperiment(
                name=name,
                description=description,
                q_start=_frozen(np.array(qi) * PAPER_JOINT_SIGN),
                q_end=_frozen(np.array(qf) * PAPER_JOINT_SIGN),
                target=_frozen(target),
                paper_visible=visible,
                paper_evaluations=evaluations,
                table_q_start=_frozen(qi),
                table_q_end=_frozen(qf),
                figure=figure,
            )
        )
    return out
