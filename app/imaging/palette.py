"""The course's colours, named for what they mean (RGB 0-255; :func:`bgr` for OpenCV images).

One palette for the 3D scene, the camera images and the plots, so that a thing keeps its
colour everywhere: the current camera and features are orange, the goal green, errors red.
A lesson names a colour from here; a new meaning gets a new name here.
"""

from __future__ import annotations

__all__ = ["bgr"]

Color = tuple[int, int, int]

# what the servo loop is doing
CURRENT: Color = (255, 140, 40)  # the camera, the current features, the tool: orange
GOAL: Color = (60, 190, 60)  # the goal camera, the desired features: green
ERROR: Color = (220, 40, 40)  # error vectors, a fault, a velocity arrow: red
ESTIMATE: Color = (150, 90, 220)  # what the controller believes (ghosts): violet
SECOND_CAMERA: Color = (40, 120, 220)  # a stereo rig's second camera: blue
RAY: Color = (200, 30, 200)  # lines of sight, point features of 2a-2c: magenta
HIGHLIGHT: Color = (40, 170, 255)  # a selected item: light blue

# neutral tones
INK: Color = (20, 20, 20)  # text and marks on a light image
DARK_GREY: Color = (60, 60, 60)
MID_GREY: Color = (150, 150, 150)
LIGHT_GREY: Color = (200, 200, 200)
PAPER: Color = (250, 250, 247)  # the background of a synthetic image
WHITE: Color = (255, 255, 255)


def bgr(rgb: Color) -> Color:
    """The same colour in OpenCV's channel order."""
    return (rgb[2], rgb[1], rgb[0])
