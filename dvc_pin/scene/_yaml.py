"""Reading a scene file node by node, so that every error names the line of the bad key.

A scene file is read as plain YAML data only, and anything beyond that is refused with
a :class:`~dvc_pin.errors.SceneError` naming the file (and the line) before any work
is done on it:

- a file larger than :data:`MAX_SCENE_BYTES` (1 MiB; the bundled scenes are ~2 kB), or
  not UTF-8;
- anchors and aliases (``&name``, ``*name``): an alias repeats a subtree, so a few
  hundred bytes of nested aliases expand to billions of nodes (the "billion laughs");
  a scene file writes each value out;
- tags other than YAML's core ones (``!foo``, ``!!python/object``, ``!!set``,
  timestamps): a scene holds strings, numbers, booleans, lists and mappings;
- nesting deeper than :data:`MAX_DEPTH` levels (a scene needs five).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from dvc_pin._checks import as_number, shown
from dvc_pin.errors import SceneError

__all__ = ["MAX_DEPTH", "MAX_SCENE_BYTES", "Keys", "Reader", "find_scene_file", "read_scene_text"]

MAX_SCENE_BYTES = 1 << 20  # 1 MiB
MAX_DEPTH = 24  # nested lists and mappings
_CORE_TAGS = frozenset(
    f"tag:yaml.org,2002:{t}" for t in ("str", "int", "float", "bool", "null", "seq", "map")
)


def find_scene_file(name_or_path: Any, bundled_dir: Path, known: Callable[[], list[str]]) -> Path:
    """The scene file ``name_or_path`` names: a file, or a bundled scene's name.

    Args:
        name_or_path: a path (``str`` or ``os.PathLike``) or a bundled scene's name.
        bundled_dir: the folder of the bundled scenes (``<name>.yaml``).
        known: the bundled scenes' names, for the message.

    Raises:
        SceneError: not a str or path, a folder, or neither a file nor a bundled scene.
    """
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise SceneError(
            "a scene is a bundled scene's name or the path of a YAML file, "
            f"not {type(name_or_path).__name__} {shown(name_or_path)}"
        )
    key = os.fspath(name_or_path)
    if not isinstance(key, str) or not key or "\0" in key:
        raise SceneError(f"{key!r} is not a usable scene name or path")
    try:
        path = Path(key).expanduser()
    except RuntimeError:  # "~someone" without a home directory: taken literally
        path = Path(key)
    try:
        if path.is_dir():
            raise SceneError(f"{path}: is a folder; give the path of a scene's YAML file")
        if path.is_file():
            return path.resolve()
        bundled = bundled_dir / f"{key}.yaml"
        if isinstance(name_or_path, str) and "/" not in key and bundled.is_file():
            return bundled.resolve()
    except OSError as exc:  # a name too long for the file system, a loop of links
        raise SceneError(f"{key!r}: cannot open it as a scene file: {exc.strerror or exc}") from None
    raise SceneError(
        f"no scene {key!r}: not a file, and the bundled scenes are {', '.join(known())}"
    )


def read_scene_text(path: Path) -> str:
    """The text of a scene file, refused if it is too large or not UTF-8.

    Raises:
        SceneError: not a readable file, larger than :data:`MAX_SCENE_BYTES`, or not UTF-8.
    """
    try:
        size = path.stat().st_size
        if size > MAX_SCENE_BYTES:
            raise SceneError(
                f"{path}: the file is {size} bytes; scene files are limited to "
                f"{MAX_SCENE_BYTES} bytes (1 MiB)"
            )
        with open(path, "rb") as f:
            data = f.read(MAX_SCENE_BYTES + 1)
    except OSError as exc:
        raise SceneError(f"{path}: cannot read the scene file: {exc.strerror or exc}") from None
    if len(data) > MAX_SCENE_BYTES:
        raise SceneError(f"{path}: scene files are limited to {MAX_SCENE_BYTES} bytes (1 MiB)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise SceneError(
            f"{path}:{line}: the file is not UTF-8 text (byte {exc.start}: {exc.reason})"
        ) from None


class _PlainLoader(yaml.SafeLoader):
    """PyYAML's safe loader refusing anchors, aliases, non-core tags and deep nesting."""

    def __init__(self, text: str, path: Path):
        super().__init__(text)
        self._path = path
        self._depth = 0

    def _refuse(self, mark: Any, message: str) -> SceneError:
        return SceneError(f"{self._path}:{mark.line + 1}: {message}")

    def compose_node(self, parent: Any, index: Any) -> Any:  # noqa: D102 - PyYAML's hook
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None) is not None:
            raise self._refuse(
                event.start_mark,
                "YAML anchors and aliases (&name, *name) are not allowed in a scene file; "
                "write each value out",
            )
        tag = getattr(event, "tag", None)
        if tag is not None and tag != "!" and self._full_tag(tag) not in _CORE_TAGS:
            raise self._refuse(event.start_mark, self._tag_message(tag))
        self._depth += 1
        if self._depth > MAX_DEPTH:
            raise self._refuse(
                event.start_mark, f"lists and mappings nested more than {MAX_DEPTH} deep"
            )
        try:
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
        if node.tag not in _CORE_TAGS:
            raise self._refuse(node.start_mark, self._tag_message(node.tag, node))
        return node

    def _full_tag(self, tag: str) -> str:
        return tag.replace("!!", "tag:yaml.org,2002:", 1) if tag.startswith("!!") else tag

    @staticmethod
    def _tag_message(tag: str, node: yaml.Node | None = None) -> str:
        if node is not None and node.tag.endswith((":timestamp", ":merge")):
            what = "a date" if node.tag.endswith(":timestamp") else "a merge key (<<)"
            return (f"{node.value!r} reads as {what}, which a scene file does not use; "
                    "quote it to make it a string")
        return (f"the YAML tag {tag!r} is not allowed in a scene file; values are plain "
                "strings, numbers, booleans, lists and mappings")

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
        if not isinstance(text, str):
            raise SceneError(f"{path}: the scene's text must be a str, not {type(text).__name__}")
        try:
            self._loader = _PlainLoader(text, path)  # rejects unprintable characters
        except yaml.YAMLError as exc:
            raise SceneError(f"{path}: not valid YAML: {exc}") from None
        try:
            self.root = self._loader.get_single_node()
        except yaml.YAMLError as exc:
            raise SceneError(f"{path}: not valid YAML: {exc}") from None
        except RecursionError:
            raise SceneError(f"{path}: lists and mappings nested too deep") from None
        finally:
            self._loader.dispose()
        if self.root is None:
            raise SceneError(f"{path}: the file is empty")

    def error(self, node: yaml.Node | None, message: str) -> SceneError:
        """A :class:`SceneError` saying ``path:line: message`` (the error is returned, not raised)."""
        line = node.start_mark.line + 1 if node is not None else "?"
        return SceneError(f"{self.path}:{line}: {message}")

    def value(self, node: yaml.Node) -> Any:
        """The Python value of a node (and of everything under it).

        Raises:
            SceneError: a value its tag cannot make (``!!int abc``).
        """
        try:
            return self._loader.construct_object(node, deep=True)
        except (yaml.YAMLError, ValueError, TypeError, OverflowError) as exc:
            raise self.error(node, f"cannot read the value {shown(node.value)}: {exc}") from None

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
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(node, f"{where} must be a finite number, got {value!r}")
        try:
            value = as_number(value, where, error=SceneError)
        except SceneError:
            raise self.error(node, f"{where} must be a finite number, got {shown(value)}") from None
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

