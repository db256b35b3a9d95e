"""dvc_pin: certified collision-free, target-in-view motions for arms with a wrist camera.

Implements dynamic visibility checking (a target stays inside the camera frustum along
a joint-space motion) and Schwarzer et al.'s dynamic collision checking on one
bisection engine, over Pinocchio and coal. Units are metres and radians throughout.
"""

from dvc_pin.camera import Frustum, PinholeCamera
from dvc_pin.certifier import Certificate, Outcome, Witness, certify
from dvc_pin.collision import CollisionChecker, CollisionResult, CollisionWitness
from dvc_pin.errors import (
    BadParameterError,
    BadTargetError,
    BadUrdfError,
    ConfigurationError,
    DvcPinError,
    IKError,
    MissingPackageError,
    RoadmapFileError,
    SceneError,
    UnknownFrameError,
    UnknownRobotError,
)
from dvc_pin.kinematics import IKResult, JointAxes, Robot, known_robots, load_robot, solve_ik
from dvc_pin.paper import PaperExperiment, paper_experiments
from dvc_pin.planning import BuildStats, PlanResult, Roadmap
from dvc_pin.scene import Obstacle, SamplingVolume, Scene, known_scenes, load_scene
from dvc_pin.visibility import PathVisibilityResult, VisibilityChecker, VisibilityResult

__version__ = "0.1.0"

__all__ = [
    "BadParameterError",
    "BadTargetError",
    "BadUrdfError",
    "BuildStats",
    "Certificate",
    "CollisionChecker",
    "CollisionResult",
    "CollisionWitness",
    "ConfigurationError",
    "DvcPinError",
    "Frustum",
    "IKError",
    "IKResult",
    "JointAxes",
    "MissingPackageError",
    "Obstacle",
    "Outcome",
    "PaperExperiment",
    "PathVisibilityResult",
    "PinholeCamera",
    "PlanResult",
    "Roadmap",
    "RoadmapFileError",
    "Robot",
    "SamplingVolume",
    "Scene",
    "SceneError",
    "UnknownFrameError",
    "UnknownRobotError",
    "VisibilityChecker",
    "VisibilityResult",
    "Witness",
    "certify",
    "known_robots",
    "known_scenes",
    "load_robot",
    "load_scene",
    "paper_experiments",
    "solve_ik",
]
