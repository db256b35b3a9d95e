"""The named items of a scene (targets, configurations): a dict that says what it has.

``scene.targets["missing"]`` raises :class:`~dvc_pin.errors.UnknownSceneItemError` (a
:class:`~dvc_pin.errors.SceneError` and a ``KeyError``) listing the names the scene
has, instead of a bare ``KeyError``. Everything else is a plain ``dict``: iteration,
``in``, ``len``, ``.items()``, ``.get(name, default)``, equality with a dict.
"""

from __future__ import annotations

from typing import Any

from dvc_pin.errors import UnknownSceneItemError

__all__ = ["NamedItems"]


class NamedItems(dict[str, Any]):
    """A ``dict`` of a scene's named items whose missing keys raise :class:`UnknownSceneItemError`.

    Args:
        items: the entries (a mapping or pairs).
        kind: what an item is, for the message (``"target"``, ``"configuration"``).
        scene: the scene's name, for the message.
    """

    def __init__(self, items: Any = (), *, kind: str = "item", scene: str = ""):
        super().__init__(items)
        self.kind = kind
        self.scene = scene

    def __missing__(self, name: Any) -> Any:
        raise UnknownSceneItemError(self.kind, name, self.keys(), self.scene)

    def __reduce__(self) -> Any:
        return (NamedItems, (dict(self),), {"kind": self.kind, "scene": self.scene})
