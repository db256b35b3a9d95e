"""Certified collision checking of joint-space segments (Schwarzer et al.; paper §II-A).

- :mod:`~dvc_pin.collision.checker`: :class:`CollisionChecker`, the user API;
- :mod:`~dvc_pin.collision.pairs`: which geometry pairs are checked;
- :mod:`~dvc_pin.collision.distances`: their clearances, lower bounds from coal;
- :mod:`~dvc_pin.collision.pair_travel`: the per-pair data of the travel bounds ℓ;
- :mod:`~dvc_pin.collision.provider` and :mod:`~dvc_pin.collision.bounds`: the per-check
  provider for the engine, one class per bound choice;
- :mod:`~dvc_pin.collision.batch`: many segments at once, level by level
  (:meth:`CollisionChecker.check_many`);
- :mod:`~dvc_pin.collision.cache`: the remembered segment ends;
- :mod:`~dvc_pin.collision.results`: :class:`CollisionResult`, :class:`CollisionWitness`.
"""

from dvc_pin.collision.checker import CollisionChecker
from dvc_pin.collision.results import CollisionResult, CollisionWitness

__all__ = ["CollisionChecker", "CollisionResult", "CollisionWitness"]
