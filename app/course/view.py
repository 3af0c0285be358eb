"""What a lesson shows, in data: the browser draws a :class:`View`, whatever made it.

A lesson's loop (anything with ``step()``, ``view()`` and the loop state the runner reads)
describes its 3D scene, image panels, plots and numbers here; the UI (app/ui) draws any view
with no lesson code. Every item has a ``name``: an item keeps its name from one view to the
next, so the UI updates it in place; a name that disappears is removed. Poses are ``T_world_x``
(4x4, metres), colours RGB 0-255, images RGB uint8. Nothing here imports viser.
"""

from __future__ import annotations

import html
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "inert",
    "ArrowSet",
    "CameraView",
    "Frame",
    "ImagePanel",
    "ImageTrail",
    "Plot",
    "PointSet",
    "Polyline",
    "TexturedPlane",
    "View",
    "markdown_matrix",
]

Color = tuple[int, int, int]


@dataclass
class Frame:
    """Coordinate axes (x red, y green, z blue) at ``T_world``."""

    name: str
    T_world: np.ndarray
    axes_length: float = 0.08  # [m]
    label: str = ""  # text drawn at the origin (plain text)


@dataclass
class CameraView:
    """A camera frustum at ``T_world_cam`` (OpenCV axes), with its image on it if given."""

    name: str
    T_world_cam: np.ndarray
    fov_y: float  # [rad] vertical field of view
    aspect: float  # width / height
    color: Color = (255, 140, 40)
    image_rgb: np.ndarray | None = None
    scale: float = 0.18  # [m] drawn depth of the frustum


@dataclass
class PointSet:
    name: str
    points_world: np.ndarray  # (N,3) [m]
    color: Color = (20, 20, 20)
    size: float = 0.02  # [m]


@dataclass
class ArrowSet:
    """Arrows from ``starts`` along ``vectors`` (both (N,3), world, metres after ``scale``)."""

    name: str
    starts_world: np.ndarray
    vectors_world: np.ndarray
    color: Color = (220, 40, 40)
    scale: float = 1.0  # drawn length = scale * |vector|


@dataclass
class Polyline:
    """A path through ``points_world`` (M,3), e.g. a trail.

    ``trail``: the path the run has traced so far (a camera's or a tool's), which the run's
    ghost keeps when the next run starts; geometry (a rod, a ray, an outline) is not a trail.
    """

    name: str
    points_world: np.ndarray
    color: Color = (255, 140, 40)
    thickness: float = 0.004  # [m]
    trail: bool = False


@dataclass
class TexturedPlane:
    """A square image lying in the xy-plane of ``T_world``, centred, columns along +x."""

    name: str
    T_world: np.ndarray
    texture_rgb: np.ndarray
    side: float  # [m]


@dataclass
class ImageTrail:
    """A path drawn in an image panel: pixels (M,2) [px], oldest first, and its colour."""

    points_px: np.ndarray
    color: Color


@dataclass
class ImagePanel:
    """An image shown in the panel (a camera's view, a projection, a diagram).

    ``trails``: the run's paths the image draws (what the run's ghost keeps). ``ghosted``:
    draws the same image again with another run's trails under its marks (as given: the
    caller fades them), or None if the image cannot show a ghost.
    """

    name: str
    image_rgb: np.ndarray
    caption: str = ""
    trails: tuple[ImageTrail, ...] = ()
    ghosted: Callable[[tuple[ImageTrail, ...]], np.ndarray] | None = None


@dataclass
class Plot:
    """A live plot: one x and named series, all the same length.

    Each series is ``(label, values)`` or ``(label, values, color)`` with an RGB colour.
    ``ghost_series`` (the same form, on the same x, NaN where it has no sample) are an
    earlier run's, drawn faded and dashed as "(previous run)".
    """

    name: str
    x: np.ndarray
    series: tuple[tuple, ...]
    x_label: str = "t [s]"
    log_y: bool = False
    y_range: tuple[float, float] | None = None  # fixed y limits; None: fit to the data
    ghost_series: tuple[tuple, ...] = ()


@dataclass
class View:
    """Everything a lesson shows at one instant."""

    frames: list[Frame] = field(default_factory=list)
    cameras: list[CameraView] = field(default_factory=list)
    points: list[PointSet] = field(default_factory=list)
    arrows: list[ArrowSet] = field(default_factory=list)
    lines: list[Polyline] = field(default_factory=list)
    planes: list[TexturedPlane] = field(default_factory=list)
    arm_q: np.ndarray | None = None  # [rad] joint positions of the Panda; None: no arm
    images: list[ImagePanel] = field(default_factory=list)
    plots: list[Plot] = field(default_factory=list)
    readout: str = ""  # markdown made by the lesson from numbers (never from user text)
    metric: str = ""  # the number that says how the run goes, for the status line


SCREW_COLUMNS = ("Tx", "Ty", "Tz", "ωx", "ωy", "ωz")  # what a Jacobian's 6 columns act on


def markdown_matrix(M: np.ndarray, digits: int = 3, columns: tuple[str, ...] = ()) -> str:
    """A readout table of the numbers of ``M`` (signed, ``digits`` decimals) under the column
    names ``columns`` (plain text; none: an empty header row, which markdown needs)."""
    M = np.atleast_2d(np.asarray(M, dtype=float))
    names = columns or ("",) * M.shape[1]
    header = "| " + " | ".join(names) + " |\n|" + "---|" * M.shape[1]
    rows = ["| " + " | ".join(f"{x:+.{digits}f}" for x in row) + " |" for row in M]
    return "\n".join([header, *rows])


def inert(text: str) -> str:
    """``text`` made inert in viser's markdown (which renders raw HTML): markdown specials
    backslashed, then HTML escaped (in this order, so the entities stay intact). For anything
    in a readout that the lesson did not write itself: a file path given on the command line,
    a device's name."""
    out = str(text)
    for ch in "\\`*_{}[]()#+-!|~":  # (">" and "<" become entities below)
        out = out.replace(ch, "\\" + ch)
    return html.escape(out, quote=True)
