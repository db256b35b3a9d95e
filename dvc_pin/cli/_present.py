"""What ``--view`` and ``--html`` do with a viewer: save the page, open it, wait for Enter.

The library's :class:`~dvc_pin.viz.Viewer` never prints or waits; the subcommands that
show a scene (``paper``, ``binpick``) hand their viewer to :func:`present`.
"""

from __future__ import annotations

import webbrowser
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from dvc_pin.viz import Viewer

__all__ = ["present"]


def present(viewer: Viewer, *, view: bool = False, html: str | Path | None = None) -> Path | None:
    """Save the viewer's page and/or show it live, as the CLI's ``--html`` and ``--view`` ask.

    Args:
        viewer: the scene to present.
        view: open the live page in the system's web browser and keep the meshcat
            server running until Enter is pressed (or stdin closes).
        html: write the self-contained page there.

    Returns:
        The page written, or None.
    """
    path = None
    if html is not None:
        path = viewer.save_html(html)
        print(f"meshcat scene saved to {path} (a self-contained page: open it in a browser)")
    if view:
        print(f"meshcat viewer at {viewer.url} (Open Controls -> Animations to replay)")
        try:
            webbrowser.open(viewer.url, new=2)
        except Exception:  # noqa: BLE001 - no browser here: the URL is printed
            pass
        try:
            input("press Enter to stop the viewer ")
        except EOFError:
            pass
    return path
