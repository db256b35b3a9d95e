"""dvc_pin: certified collision-free, target-in-view motions for arms with a wrist camera.

Implements dynamic visibility checking (a target stays inside the camera frustum along
a joint-space motion) and Schwarzer et al.'s dynamic collision checking on one
bisection engine, over Pinocchio and coal. Units are metres and radians throughout.

The top level exports what a user calls; everything else stays importable from its
subpackage (``dvc_pin.certifier``, ``dvc_pin.travel``, ``dvc_pin.errors``, ...), see
``docs/architecture.md``.
"""

from dvc_pin.camera import PinholeCamera
from dvc_pin.collision import CollisionChecker, CollisionResult
from dvc_pin.errors import DvcPinError
from dvc_pin.kinematics import Robot, known_robots, load_robot, solve_ik
from dvc_pin.paper import paper_experiments
from dvc_pin.planning import PlanResult, Roadmap
from dvc_pin.scene import Scene, known_scenes, load_scene
from dvc_pin.targets import Sphere
from dvc_pin.visibility import PathVisibilityResult, VisibilityChecker, VisibilityResult

__version__ = "0.2.0"

__all__ = [
    "CollisionChecker",
    "CollisionResult",
    "DvcPinError",
    "PathVisibilityResult",
    "PinholeCamera",
    "PlanResult",
    "Roadmap",
    "Robot",
    "Scene",
    "Sphere",
    "VisibilityChecker",
    "VisibilityResult",
    "known_robots",
    "known_scenes",
    "load_robot",
    "load_scene",
    "paper_experiments",
    "solve_ik",
]
