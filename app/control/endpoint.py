"""Whether the controller observes the end-effector (tutorial Section III; IV-A).

*Endpoint open-loop* (EOL): the camera sees only the target; the tool is located through
the robot's kinematics, so calibration errors move where it ends (eqs 21, 23). *Endpoint
closed-loop* (ECL): the camera sees the tool and the target, and their difference is the
error, so zero error means the tool is on the target (eqs 24, 25).
"""

from __future__ import annotations

from app.core.choice import Choice

__all__ = ["Endpoint"]


class Endpoint(Choice):
    """The ``endpoint`` choice of lessons 3 and 4a (the keys ``--set`` takes)."""

    EOL = "EOL"
    ECL = "ECL"
