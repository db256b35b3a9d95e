"""3D views of robots, scenes, frustums and paths in meshcat (a browser page).

Nothing in checking or planning imports this package: the viewer reads results.
"""

from dvc_pin.viz.viewer import Viewer, frustum_corners, present

__all__ = ["Viewer", "frustum_corners", "present"]
