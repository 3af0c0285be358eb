"""Marks drawn on synthetic images (OpenCV, sub-pixel and anti-aliased): dots, rings and
crosses at image points, and whole image lines given in homogeneous pixel coordinates.

Pixel coordinates are OpenCV's: the centre of pixel (i, j) is at (i, j). Colours are in the
image's own channel order (the caller's RGB or BGR).
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["draw_image_line", "draw_marks", "draw_message"]

SHIFT = 4  # fractional bits of OpenCV's sub-pixel drawing
SUB = 1 << SHIFT
WARNING_ON_BOX = (80, 80, 255)  # BGR: a light red, legible on the message's dark box
MESSAGE_BOX = (20, 20, 20)
MESSAGE_BOX_ALPHA = 0.75  # the box darkens the image under the message, keeping a hint of it
MESSAGE_SCALE = 0.9  # Hershey font scale of the message
MESSAGE_MARGIN = 12  # [px] around the message's lines
MESSAGE_LINES = 3


def draw_marks(
    image_bgr: np.ndarray,
    points_px: np.ndarray,
    color: tuple[int, int, int],
    style: str = "dot",
    size_px: float = 3.0,
) -> None:
    """Marks at ``points_px`` (N,2) on ``image_bgr``, in place: "dot", "ring" or "cross".

    Non-finite points and points far outside the image are skipped.
    """
    h, w = image_bgr.shape[:2]
    r = int(round(size_px * SUB))
    for x, y in np.asarray(points_px, dtype=float).reshape(-1, 2):
        if not (np.isfinite(x) and np.isfinite(y)) or not (-w < x < 2 * w and -h < y < 2 * h):
            continue
        c = (int(round(x * SUB)), int(round(y * SUB)))
        if style == "dot":
            cv2.circle(image_bgr, c, r, color, -1, cv2.LINE_AA, SHIFT)
        elif style == "ring":
            cv2.circle(image_bgr, c, r, color, 1, cv2.LINE_AA, SHIFT)
        else:
            cv2.line(image_bgr, (c[0] - r, c[1] - r), (c[0] + r, c[1] + r), color, 1,
                     cv2.LINE_AA, SHIFT)  # fmt: skip
            cv2.line(image_bgr, (c[0] - r, c[1] + r), (c[0] + r, c[1] - r), color, 1,
                     cv2.LINE_AA, SHIFT)  # fmt: skip


def draw_image_line(
    image: np.ndarray, line_px, color: tuple[int, int, int], thickness: int = 1
) -> bool:
    """The whole line ``a x + b y + c = 0`` (``line_px = (a, b, c)``, pixels) across
    ``image``, in place; False (nothing drawn) when it misses the image or is undefined."""
    a, b, c = (float(x) for x in line_px)
    norm = np.hypot(a, b)
    if not (np.isfinite(norm) and np.isfinite(c)) or norm < 1e-12:
        return False
    a, b, c = a / norm, b / norm, c / norm
    h, w = image.shape[:2]
    if abs(c) > 2.0 * (w + h):
        return False  # farther from the pixel origin than any pixel
    x0, y0 = -a * c, -b * c  # the line's point nearest the pixel origin
    reach = 4.0 * (w + h)
    p = np.array([x0 - b * reach, y0 + a * reach])
    q = np.array([x0 + b * reach, y0 - a * reach])
    inside, p1, p2 = cv2.clipLine(
        (0, 0, w * SUB, h * SUB),
        tuple(np.round(p * SUB).astype(int)),
        tuple(np.round(q * SUB).astype(int)),
    )
    if not inside:
        return False
    cv2.line(image, p1, p2, color, thickness, cv2.LINE_AA, SHIFT)
    return True


def draw_message(
    image: np.ndarray,
    message: str,
    color: tuple[int, int, int] = WARNING_ON_BOX,
    max_lines: int = MESSAGE_LINES,
) -> None:
    """``message`` across the top of a 640 px camera image, on a dark box, in place.

    Sized for the panel, which shows the image about 330 px wide: a 0.9 Hershey scale (about
    20 px capitals, 10 px on screen) and about 34 characters a line, wrapped at words; a word
    longer than a line is cut; at most ``max_lines`` lines, the last one ending in "...".
    ``color`` is in the image's channel order (the default is BGR; RGB: ``(255, 80, 80)``).
    """
    font, scale, thickness = cv2.FONT_HERSHEY_SIMPLEX, MESSAGE_SCALE, 2
    width = image.shape[1] - 2 * MESSAGE_MARGIN

    def fits(text: str) -> bool:
        return cv2.getTextSize(text, font, scale, thickness)[0][0] <= width

    lines: list[str] = []
    for word in message.split():
        trial = f"{lines[-1]} {word}" if lines else word
        if lines and fits(trial):
            lines[-1] = trial
        else:
            while not fits(word) and len(word) > 1:  # a word longer than a line is cut
                cut = next(n for n in range(len(word) - 1, 0, -1) if fits(word[:n]))
                lines.append(word[:cut])
                word = word[cut:]
            lines.append(word)
    if len(lines) > max_lines:
        last = lines[max_lines - 1]
        while last and not fits(last + "..."):
            last = last[:-1]
        lines = lines[: max_lines - 1] + [last + "..."]
    (_, text_h), _ = cv2.getTextSize("Ag", font, scale, thickness)
    step = int(text_h * 1.7)
    bottom = min(image.shape[0], MESSAGE_MARGIN + step * len(lines) + MESSAGE_MARGIN // 2)
    box = image[:bottom]
    box[:] = (box * (1 - MESSAGE_BOX_ALPHA) + np.array(MESSAGE_BOX) * MESSAGE_BOX_ALPHA).astype(
        np.uint8
    )
    for i, line in enumerate(lines):
        y = MESSAGE_MARGIN + text_h + step * i
        cv2.putText(image, line, (MESSAGE_MARGIN, y), font, scale, color, thickness, cv2.LINE_AA)
