"""How far things travel along a joint-space segment: the ℓ of Eq. (1).

- :mod:`dvc_pin.travel.target`: a base-fixed target, seen from the camera frame (the
  paper's Eq. (4) and tighter bounds) — for the visibility check;
- :mod:`dvc_pin.travel.body`: any point of a robot geometry, relative to the world or
  to another robot body (Schwarzer et al.) — for the collision check;
- :mod:`dvc_pin.travel.tent`: the tent integral both use.
"""

from dvc_pin.travel.body import MotionBounds, SupportPoints, support_points
from dvc_pin.travel.target import BOUNDS, bound_paper, bound_tight, paper_radii
from dvc_pin.travel.tent import tent_integral

__all__ = [
    "BOUNDS",
    "MotionBounds",
    "SupportPoints",
    "bound_paper",
    "bound_tight",
    "paper_radii",
    "support_points",
    "tent_integral",
]
