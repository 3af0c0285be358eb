"""Why a servo run stops: the one fault type, and the two checks every loop makes.

A stage of the pipeline (:mod:`app.sim.pipeline`) that cannot go on raises
:class:`ServoFault` with a sentence for the student; the pipeline catches it and stops the run
with that sentence as its ``stop_reason``. Nothing raises past the loop: a point behind the
camera, a feature leaving the image, a singular Jacobian, a non-finite command or a runaway
camera all end the run with a readable reason.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "RUNAWAY_DEPTH_M",
    "RUNAWAY_SPEED",
    "ServoFault",
    "command_fault",
    "raise_view_fault",
    "view_fault",
]

RUNAWAY_DEPTH_M = 100.0  # a camera this far from the target has diverged
RUNAWAY_SPEED = 1e3  # a commanded speed above this [m/s or rad/s] has diverged


class ServoFault(RuntimeError):
    """A state the loop cannot act on; the message says why, for a student."""


def view_fault(proj) -> tuple[str, int] | None:
    """The first thing that makes projected points (an :class:`~app.core.camera.Projection`)
    unusable to a loop, as ``(kind, i)``: ``"behind"`` (point i is behind the camera),
    ``"outside"`` (feature i has left the image) or ``"runaway"`` (point i, the farthest, is
    more than :data:`RUNAWAY_DEPTH_M` away: the camera has diverged); None when every point
    can be used. Each sense stage words its stop."""
    if proj.behind.any():
        return "behind", int(np.flatnonzero(proj.behind)[0])
    if proj.outside.any():
        return "outside", int(np.flatnonzero(proj.outside)[0])
    if float(proj.depth.max()) > RUNAWAY_DEPTH_M:
        return "runaway", int(np.argmax(proj.depth))
    return None


def raise_view_fault(proj, behind: str, outside: str, runaway: str, names=None) -> None:
    """Raise :class:`ServoFault` when :func:`view_fault` finds a point the loop cannot use,
    worded by the template of its kind. A template may name ``i`` (the point), ``name``
    (``names[i]``, or ``i``), ``z`` (its depth [m]) and ``u``, ``v`` (its pixel)."""
    fault = view_fault(proj)
    if fault is None:
        return
    kind, i = fault
    u, v = proj.px[i]
    name = i if names is None else names[i]
    template = {"behind": behind, "outside": outside, "runaway": runaway}[kind]
    raise ServoFault(template.format(i=i, name=name, z=proj.depth[i], u=u, v=v))


def command_fault(screw: np.ndarray) -> str | None:
    """Why a commanded screw stops a run (not finite, or faster than :data:`RUNAWAY_SPEED`),
    or None."""
    if not np.all(np.isfinite(screw)):
        return "diverged: the commanded velocity is not finite"
    if float(np.abs(screw).max()) > RUNAWAY_SPEED:
        return "diverged: the commanded velocity exceeds 1000 m/s or rad/s"
    return None
