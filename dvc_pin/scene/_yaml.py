"""Reading a scene file node by node, so that every error names the line of the bad key."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from dvc_pin.errors import SceneError

__all__ = ["Keys", "Reader"]

Keys = dict[str, tuple[yaml.Node, yaml.Node]]
"""A mapping's entries: key -> (key node, value node)."""


class Reader:
    """Walks PyYAML's node tree so that every error can name the line of the bad key.

    Args:
        text: the file's content.
        path: the file (named in every error).

    Raises:
        SceneError: the text is not valid YAML, or empty.
    """

    def __init__(self, text: str, path: Path):
        self.path = path
        self._loader = yaml.SafeLoader(text)
        try:
            self.root = self._loader.get_single_node()
        except yaml.YAMLError as exc:
            raise SceneError(f"{path}: not valid YAML: {exc}") from None
        finally:
            self._loader.dispose()
        if self.root is None:
            raise SceneError(f"{path}: the file is empty")

    def error(self, node: yaml.Node | None, message: str) -> SceneError:
        """A :class:`SceneError` saying ``path:line: message`` (the error is returned, not raised)."""
        line = node.start_mark.line + 1 if node is not None else "?"
        return SceneError(f"{self.path}:{line}: {message}")

    def value(self, node: yaml.Node) -> Any:
        """The Python value of a node (and of everything under it)."""
        return self._loader.construct_object(node, deep=True)

    def mapping(
        self,
        node: yaml.Node,
        where: str,
        *,
        required: tuple[str, ...] = (),
        optional: tuple[str, ...] = (),
    ) -> Keys:
        """The entries of a mapping node, its keys checked.

        Args:
            node: the node.
            where: what it is, for the messages (``"obstacle 'crate'"``).
            required: keys it must have.
            optional: further keys it may have; with neither, any string key is allowed.

        Raises:
            SceneError: not a mapping, a key that is not a string, given twice, not
                allowed, or missing.
        """
        if not isinstance(node, yaml.MappingNode):
            raise self.error(node, f"{where} must be a mapping (key: value)")
        out: Keys = {}
        allowed = (*required, *optional)
        for key_node, value_node in node.value:
            key = self.value(key_node)
            if not isinstance(key, str):
                raise self.error(key_node, f"{where}: keys must be strings, got {key!r}")
            if key in out:
                raise self.error(key_node, f"{where}: key {key!r} is given twice")
            if allowed and key not in allowed:
                raise self.error(
                    key_node, f"{where}: unknown key {key!r}; allowed keys are {', '.join(allowed)}"
                )
            out[key] = (key_node, value_node)
        for key in required:
            if key not in out:
                raise self.error(node, f"{where}: missing key {key!r}")
        return out

    def number(
        self, node: yaml.Node, where: str, *, positive: bool = False, nonnegative: bool = False
    ) -> float:
        """A finite number (not a bool), optionally > 0 or >= 0."""
        value = self.value(node)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
            raise self.error(node, f"{where} must be a finite number, got {value!r}")
        if positive and value <= 0:
            raise self.error(node, f"{where} must be positive, got {value!r}")
        if nonnegative and value < 0:
            raise self.error(node, f"{where} must not be negative, got {value!r}")
        return float(value)

    def vector(
        self, node: yaml.Node, where: str, n: int | None = 3, *, positive: bool = False
    ) -> np.ndarray:
        """A list of ``n`` finite numbers (any length when ``n`` is None) as an array."""
        if not isinstance(node, yaml.SequenceNode):
            raise self.error(node, f"{where} must be a list of {n or 'some'} numbers")
        if n is not None and len(node.value) != n:
            raise self.error(node, f"{where} must have {n} numbers, got {len(node.value)}")
        return np.array(
            [self.number(v, f"{where}[{i}]", positive=positive) for i, v in enumerate(node.value)]
        )

    def string(self, node: yaml.Node, where: str) -> str:
        """A non-empty string."""
        value = self.value(node)
        if not isinstance(value, str) or not value:
            raise self.error(node, f"{where} must be a non-empty string, got {value!r}")
        return value

    def boolean(self, node: yaml.Node, where: str) -> bool:
        """``true`` or ``false``."""
        value = self.value(node)
        if not isinstance(value, bool):
            raise self.error(node, f"{where} must be true or false, got {value!r}")
        return value

    def pose(self, keys: Keys, where: str) -> pin.SE3:
        """The pose given by the optional ``xyz`` [m] and ``rpy`` [rad] entries of a mapping."""
        xyz = self.vector(keys["xyz"][1], f"{where}.xyz") if "xyz" in keys else np.zeros(3)
        rpy = self.vector(keys["rpy"][1], f"{where}.rpy") if "rpy" in keys else np.zeros(3)
        return pin.SE3(pin.rpy.rpyToMatrix(*rpy), xyz)
