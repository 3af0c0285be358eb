"""Where a tab's panels go: the figures docked left, the controls docked right, the 3D view between.

Sized for a 1400 x 900 browser window, where the camera image, the status line, the run
controls and the current step must all be in view at once: the main panel (picker, status, run
controls, tabs) is docked right at :data:`MAIN_PANEL_WIDTH`; the lesson's images and readout
are a panel docked left, as wide as lets its images stack in the window's height
(:func:`figure_column_width`).
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = [
    "FIGURE_COLUMN_MAX",
    "FIGURE_COLUMN_MIN",
    "MAIN_PANEL_WIDTH",
    "figure_column_width",
    "framed_between_columns",
    "place_main_panel",
]

MAIN_PANEL_WIDTH = 430  # [px] the right column: picker, status, run controls, the tabs
FIGURE_COLUMN_MAX = 470  # [px] one 640 x 480 camera image at about 0.7 scale
FIGURE_COLUMN_MIN = 340  # [px] narrower, a camera image's marks no longer read at a glance
FIGURE_HEIGHT = 800  # [px] of a 900 px window left for images, under the panel's chrome
# The 3D view between the two columns is about 500 x 900 px at 1400 x 900: portrait, so it
# sees about half as wide as the landscape views the lessons' viewpoints were chosen in.
VIEW_PULLBACK = 1.6  # how much farther from what it looks at a viewpoint is moved
IMAGE_CHROME = (30, 28)  # [px] width (padding) and height (caption) an image takes beyond itself


def figure_column_width(shapes: Sequence[tuple[int, ...]]) -> int:
    """The figure column's width [px] for images of array ``shapes`` (rows, columns, ...)
    stacked one under the other: the widest at which they all fit in :data:`FIGURE_HEIGHT`,
    and no wider than the widest image's pixels, within [:data:`FIGURE_COLUMN_MIN`,
    :data:`FIGURE_COLUMN_MAX`] (more images than fit: the column scrolls)."""
    if not shapes:
        return FIGURE_COLUMN_MIN
    pad, caption = IMAGE_CHROME
    height_per_width = sum(rows / cols for rows, cols, *_ in shapes)
    fitting = (FIGURE_HEIGHT - caption * len(shapes)) / height_per_width + pad
    widest = max(cols for _, cols, *_ in shapes) + pad
    return int(max(FIGURE_COLUMN_MIN, min(fitting, FIGURE_COLUMN_MAX, widest)))


def place_main_panel(gui) -> None:
    """Dock viser's main panel (the controls) to the right edge at :data:`MAIN_PANEL_WIDTH`."""
    main = gui.main_panel
    main.dock_right()
    main.set_width(MAIN_PANEL_WIDTH)


def framed_between_columns(
    eye: Sequence[float], target: Sequence[float]
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """A viewpoint ``eye`` [m] looking at ``target`` [m], moved back along its line of sight
    by :data:`VIEW_PULLBACK` so that what it framed in a wide view fits the narrow 3D view."""
    eye_far = tuple(t + VIEW_PULLBACK * (e - t) for e, t in zip(eye, target, strict=True))
    return eye_far, tuple(target)
