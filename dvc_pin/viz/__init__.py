"""3D views of robots, scenes, frustums and paths in meshcat (a browser page).

:class:`Viewer` draws, in a meshcat window (a web page served on localhost, or a
Jupyter cell):

- the robot at a configuration, with Pinocchio's ``MeshcatVisualizer`` (its visual
  or its collision geometry);
- the scene's obstacles (any object with ``name``, ``kind``, ``size``, ``placement``,
  ``color``, and optionally ``geometry``, the coal shape the collision checker uses —
  when present it is drawn, so the picture shows what is checked);
- the camera frustum as a translucent pyramid with its edges, to a chosen depth along
  the optical axis, moving with the camera frame;
- the target as a sphere and the line of sight from the camera to it;
- a roadmap (the tool positions of its vertices, optionally its edges; hidden until
  asked for);
- a path, animated with meshcat's animation controls (play, pause, a time scrubber):
  the robot, the frustum and the sight line move together and the sight line turns
  red on a segment that failed the visibility check.

``viewer.save_html(path)`` writes a self-contained page (meshcat's JavaScript is
inlined) that opens offline; ``viewer.static_cell()`` embeds that page in a notebook's
output (it shows in a saved notebook), ``viewer.jupyter_cell()`` the live view. The
viewer never prints or waits for a person: the command line's ``--view`` and ``--html``
do that.

Nothing in the planning and checking modules imports this package: a viewer reads
results, it is not needed to produce them.

Meshcat's scene is in the robot's world frame (metres); the tree of nodes this package
writes is ``robot/...`` (Pinocchio's), ``scene/<obstacle>``, ``camera/frustum``,
``target``, ``sight/{ok,fail}``, ``roadmap/{vertices,edges}``, ``path`` and ``floor``.

Modules, in the order a drawing is built: :mod:`~dvc_pin.viz.geometry` (pure numpy:
frustum corners and faces, poses, the floor grid, the viewpoint),
:mod:`~dvc_pin.viz.style` (colours), :mod:`~dvc_pin.viz.robot` (visual meshes read part
by part with :mod:`dvc_pin.meshes`), :mod:`~dvc_pin.viz.scene` (obstacles, frustum, target,
sight line), :mod:`~dvc_pin.viz.roadmap`, :mod:`~dvc_pin.viz.animation`,
:mod:`~dvc_pin.viz.page` (background, the browser's camera, HTML), and
:mod:`~dvc_pin.viz.viewer`, the façade over them.
"""

from dvc_pin.viz.geometry import frustum_corners
from dvc_pin.viz.viewer import Viewer

__all__ = ["Viewer", "frustum_corners"]
