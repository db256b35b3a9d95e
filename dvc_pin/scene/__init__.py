"""Scenes: a robot placed in a world of obstacles, with its camera, tool and targets.

:func:`load_scene` reads a scene file (its format is documented in
:mod:`dvc_pin.scene.loader`) into a :class:`Scene`. Modules: :mod:`~dvc_pin.scene.model`
(the values: :class:`Obstacle`, :class:`SamplingVolume`, :class:`Scene`),
:mod:`~dvc_pin.scene.items` (the named targets and configurations),
:mod:`~dvc_pin.scene.shapes` (obstacles and their coal geometry from their entries),
:mod:`~dvc_pin.scene.loader` (the file: robot, base placement, frames, the rest).
"""

from dvc_pin.scene.loader import known_scenes, load_scene
from dvc_pin.scene.model import Obstacle, SamplingVolume, Scene

__all__ = ["Obstacle", "SamplingVolume", "Scene", "known_scenes", "load_scene"]
