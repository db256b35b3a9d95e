"""Certified collision checking of joint-space segments (Schwarzer et al.; paper §II-A)."""

from dvc_pin.collision.checker import CollisionChecker, CollisionResult, CollisionWitness

__all__ = ["CollisionChecker", "CollisionResult", "CollisionWitness"]
