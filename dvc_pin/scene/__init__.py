"""Scenes: a robot placed in a world of obstacles, with its camera, tool and targets."""

from dvc_pin.scene.loader import Obstacle, SamplingVolume, Scene, known_scenes, load_scene

__all__ = ["Obstacle", "SamplingVolume", "Scene", "known_scenes", "load_scene"]
