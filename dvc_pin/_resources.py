"""Where dvc_pin finds its bundled robots and scenes, and example-robot-data's files."""

from __future__ import annotations

import sys
from functools import cache
from pathlib import Path

from dvc_pin.errors import MissingPackageError

_PACKAGE_DIR = Path(__file__).resolve().parent


def data_dir(kind: str) -> Path:
    """The folder holding the bundled ``robots`` or ``scenes``.

    A wheel ships them inside the package as ``dvc_pin/_data/<kind>``; an editable
    install or a source checkout has them at the top of the repository.
    """
    for candidate in (_PACKAGE_DIR / "_data" / kind, _PACKAGE_DIR.parent / kind):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        f"dvc_pin's bundled {kind!r} folder is missing (looked in "
        f"{_PACKAGE_DIR / '_data' / kind} and {_PACKAGE_DIR.parent / kind}); "
        "reinstall dvc_pin"
    )


@cache
def example_robot_data_share() -> Path:
    """The ``share`` folder of example-robot-data's cmeel prefix.

    The example-robot-data wheel installs only data, under
    ``<site-packages>/cmeel.prefix/share/example-robot-data``; it has no Python
    module to import, so it is found by walking ``sys.path``. The returned folder is
    the one to pass as ``package_dirs`` so that ``package://example-robot-data/...``
    URIs resolve.

    Raises:
        MissingPackageError: when no entry of ``sys.path`` leads to it.
    """
    seen: set[Path] = set()
    for entry in sys.path:
        if not entry:
            continue
        path = Path(entry).resolve()
        # Either site-packages itself, or cmeel.prefix/lib/pythonX.Y/site-packages.
        candidates = [path / "cmeel.prefix" / "share"]
        for parent in path.parents:
            if parent.name == "cmeel.prefix":
                candidates.append(parent / "share")
                break
        for share in candidates:
            if share in seen:
                continue
            seen.add(share)
            if (share / "example-robot-data" / "robots").is_dir():
                return share
    raise MissingPackageError("example-robot-data", "to load this robot")
