"""What a visibility checker's verdicts depend on: its fingerprint, and the check of a copy."""

from __future__ import annotations

import dataclasses
import hashlib
from typing import TYPE_CHECKING

import numpy as np

from dvc_pin.errors import ModelMismatchError

if TYPE_CHECKING:
    from dvc_pin.visibility.checker import VisibilityChecker

__all__ = ["check_fingerprint", "checker_fingerprint"]


def checker_fingerprint(checker: VisibilityChecker) -> str:
    """sha256 (hex) of everything the checker's verdicts depend on.

    The robot's :meth:`~dvc_pin.kinematics.Robot.fingerprint`, the camera chain the
    checker holds (the supporting joints' constants, the frame's placement), the
    camera's parameters, the frame and the settings. A pickled copy must have its
    original's (checked on unpickling, :func:`check_fingerprint`).
    """
    chain = checker.chain
    h = hashlib.sha256(b"dvc_pin.visibility/1")
    h.update(checker.robot.fingerprint().encode())
    h.update(f"{chain.frame}|{chain.frame_id}|{chain.joint_ids}".encode())
    arrays = [chain.hops, chain.reach, chain.origins, chain.axes, chain.tip_rotation,
              chain.tip_translation]
    arrays += [a for link in chain.links for a in (link.rotation, link.translation, link.axis)]
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype="<f8").tobytes())
    h.update(repr(dataclasses.astuple(checker.camera)).encode())
    h.update(repr((checker.frame, checker.bound, checker.tolerance, checker.max_evaluations,
                   checker.derivative_test)).encode())
    if checker.occlusion:  # the line of sight: its settings and the occluders
        h.update(repr((checker.sight_clearance, checker.sight_radius,
                       sorted(checker.sight_excluded_links or ()))).encode())
        if checker.scene is not None:
            h.update(checker.scene.fingerprint().encode())
    return h.hexdigest()


def check_fingerprint(checker: VisibilityChecker, shipped: str) -> None:
    """Refuse a copy (an unpickled checker) whose fingerprint is not its original's.

    Raises:
        ModelMismatchError: the copy would check another model.
    """
    if checker_fingerprint(checker) != shipped:
        raise ModelMismatchError(
            f"the visibility checker unpickled for {checker.robot.name!r} (frame {checker.frame!r}) "
            "has another fingerprint than the one it was pickled with: it would check "
            "another model (an SRDF file it reads changed); build the checker again"
        )
