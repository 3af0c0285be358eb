"""Text with the course's symbols (‖e‖, ω, σ, θ, ᵉu) in an image, by OpenCV 5's ``FontFace``.

OpenCV's Hershey fonts draw only ASCII. :func:`font` opens the first TrueType font with Greek
found on this machine (DejaVu Sans on Debian, Ubuntu, Fedora, Arch; Arial Unicode on macOS;
Arial on Windows); without one it falls back to OpenCV's built-in ``sans``, and a character
that font lacks is written in ASCII (``‖`` as ``||``, ``ω`` as ``w``) rather than as ``?``.
Sizes are the font's pixel height; origins are the left end of the baseline, as
``cv2.putText``. Every function draws in place, in the image's own channel order.
"""

from __future__ import annotations

import functools
from pathlib import Path

import cv2
import numpy as np

__all__ = ["draw_text", "ellipsize", "font", "text_width", "wrap"]

FONT_FILES = (
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",  # Debian, Ubuntu
    "/usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf",  # Fedora
    "/usr/share/fonts/TTF/DejaVuSans.ttf",  # Arch
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/System/Library/Fonts/Supplemental/Arial Unicode.ttf",  # macOS
    "/Library/Fonts/Arial Unicode.ttf",
    "C:/Windows/Fonts/arial.ttf",
)
BUILTIN = "sans"  # OpenCV 5's own font: Latin only
ASCII_FOR = {
    "‖": "||", "ω": "w", "Ω": "W", "σ": "s", "θ": "th", "λ": "l", "Δ": "D", "ᵉ": "e",
    "Ṗ": "P'", "ṙ": "r'", "▬": "-",
}  # fmt: skip


@functools.cache
def font() -> cv2.FontFace:
    """The font every caption and plot label is drawn with (see the module docstring)."""
    for path in FONT_FILES:
        if Path(path).is_file():
            face = cv2.FontFace(path)
            if face.getName():  # an unreadable file gives a face without a name
                return face
    return cv2.FontFace(BUILTIN)


@functools.cache
def _has_glyph(char: str) -> bool:
    """Whether :func:`font` draws ``char`` (a missing glyph is drawn as ``?``)."""

    def drawn(text: str) -> np.ndarray:
        image = np.zeros((40, 40), np.uint8)
        cv2.putText(image, text, (4, 30), 255, font(), 24)
        return image

    return char == "?" or not np.array_equal(drawn(char), drawn("?"))


@functools.lru_cache(maxsize=4096)
def _drawable(text: str) -> str:
    """``text`` with the characters the font lacks written in ASCII."""
    if text.isascii():
        return text
    return "".join(c if c.isascii() or _has_glyph(c) else ASCII_FOR.get(c, c) for c in text)


@functools.lru_cache(maxsize=4096)
def text_width(text: str, size_px: int) -> int:
    """Width [px] of ``text`` drawn at ``size_px`` (remembered: labels repeat every frame)."""
    if not text:
        return 0
    _, _, width, _ = cv2.getTextSize((0, 0), _drawable(text), (0, 0), font(), size_px)
    return int(width)


def draw_text(image: np.ndarray, text: str, origin_px, color, size_px: int) -> int:
    """``text`` with its baseline starting at ``origin_px``; the x [px] where it ends."""
    if not text:
        return int(origin_px[0])
    end, _ = cv2.putText(
        image, _drawable(text), (int(origin_px[0]), int(origin_px[1])), color, font(), size_px
    )
    return int(end[0])


def ellipsize(text: str, width_px: int, size_px: int) -> str:
    """``text``, cut and ended with "…" if it is wider than ``width_px``."""
    if text_width(text, size_px) <= width_px:
        return text
    while text and text_width(text + "…", size_px) > width_px:
        text = text[:-1]
    return text.rstrip() + "…"


def wrap(text: str, width_px: int, size_px: int, max_lines: int = 2) -> list[str]:
    """``text`` broken at spaces into lines no wider than ``width_px``; at most ``max_lines``,
    the last one ellipsized if the text goes on."""
    lines: list[str] = []
    words = text.split()
    while words and len(lines) < max_lines:
        line = words.pop(0)
        while words and text_width(f"{line} {words[0]}", size_px) <= width_px:
            line = f"{line} {words.pop(0)}"
        lines.append(line)
    if words:
        lines[-1] = lines[-1] + " " + " ".join(words)
    return [ellipsize(line, width_px, size_px) for line in lines]
