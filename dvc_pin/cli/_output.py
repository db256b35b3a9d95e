"""What the subcommands write: output folders checked before any work, JSON without NaN.

:func:`output_folder` refuses an ``--out`` that is an existing file (or lies below one)
with a :class:`~dvc_pin.errors.BadParameterError` at once, not after a roadmap has been
built; :func:`json_text` writes strict JSON (``NaN`` and ``Infinity`` are not JSON:
they become ``null``); :func:`parse_numbers` reads a configuration given as JSON or a
comma list into a finite array, whatever the text.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from dvc_pin._checks import as_array, shown
from dvc_pin.errors import BadParameterError, ConfigurationError

__all__ = ["json_text", "jsonable", "output_folder", "output_file", "parse_numbers"]


def counted(n: int, singular: str, plural: str | None = None) -> str:
    """``"1 trajectory"``, ``"3 trajectories"``: ``n`` and the noun it takes."""
    return f"{n} {singular if n == 1 else (plural or singular + 's')}"


def output_folder(path: Path | str, option: str = "--out") -> Path:
    """``path`` as a folder to write into: refused if it, or a parent, is an existing file.

    Raises:
        BadParameterError: naming the option and the file in the way.
    """
    folder = Path(path)
    for candidate in (folder, *folder.parents):
        if candidate.exists() and not candidate.is_dir():
            what = "is a file" if candidate == folder else f"lies below the file {str(candidate)!r}"
            raise BadParameterError(f"{option} {str(folder)!r} {what}; give a folder")
    return folder


def output_file(path: Path | str, option: str) -> Path:
    """``path`` as a file to write: refused if it is a folder or lies below a file.

    Raises:
        BadParameterError: naming the option.
    """
    file = Path(path)
    if file.is_dir():
        raise BadParameterError(f"{option} {str(file)!r} is a folder; give a file name")
    output_folder(file.parent, option)
    return file


def jsonable(value: Any) -> Any:
    """``value`` with NaN and infinities replaced by None and numpy values made plain."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def json_text(value: Any) -> str:
    """Strict JSON of ``value`` (indented): no ``NaN`` or ``Infinity``, which are not JSON."""
    return json.dumps(jsonable(value), indent=2, allow_nan=False)


def parse_numbers(text: str, nq: int, name: str, known: str) -> np.ndarray:
    """A JSON list or a comma list of ``nq`` finite numbers.

    Args:
        text: the argument.
        nq: how many numbers.
        name: the argument's name, for messages.
        known: the named configurations there are, for messages.

    Raises:
        ConfigurationError: not a list of ``nq`` finite numbers.
    """
    wanted = (f"{name} {shown(text)} is neither a named configuration of the scene ({known}) "
              f"nor a list of {nq} numbers (JSON or comma-separated)")
    try:
        values: Any = (json.loads(text) if text.startswith("[")
                       else [float(v) for v in text.split(",") if v.strip()])
    except (ValueError, RecursionError):
        raise ConfigurationError(wanted) from None
    if isinstance(values, list) and any(isinstance(v, (str, bool, list, dict)) or v is None
                                        for v in values):
        raise ConfigurationError(f"{wanted}; got {shown(values)}")
    return as_array(values, name, shape=(nq,), error=ConfigurationError, what="numbers [rad or m]")

