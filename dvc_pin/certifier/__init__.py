"""The one bisection engine behind every certified check (paper Eq. (1)).

:func:`certify` bisects a joint-space segment until every channel of a
:class:`Provider` passes Eq. (1) on every piece, or a sample fails. Visibility and
collision are two providers of the same two things: clearances and travel bounds.
"""

from dvc_pin.certifier.engine import Certificate, Outcome, TreeNode, Witness, certify
from dvc_pin.certifier.provider import Provider

__all__ = ["Certificate", "Outcome", "Provider", "TreeNode", "Witness", "certify"]
