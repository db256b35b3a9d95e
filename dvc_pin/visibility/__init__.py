"""Dynamic visibility checking (paper §III): does a 3D target stay in the camera's view?

- :mod:`.checker`: :class:`VisibilityChecker`, the user API;
- :mod:`.provider`: the per-check provider the engine bisects with;
- :mod:`.results`: :class:`VisibilityResult`, :class:`PathVisibilityResult`.
"""

from dvc_pin.visibility.checker import VisibilityChecker
from dvc_pin.visibility.provider import FrustumProvider
from dvc_pin.visibility.results import PathVisibilityResult, VisibilityResult

__all__ = ["FrustumProvider", "PathVisibilityResult", "VisibilityChecker", "VisibilityResult"]
