"""Text for viser's markdown: equations as MathML, and escaping of anything not ours.

viser's markdown renders raw HTML and has no LaTeX: equations are converted to MathML
(which Chromium renders), and every string that is not a trusted literal goes through
:func:`escape` first. An equation is cut at its top-level commas and ``\\quad`` s into parts
that wrap onto several lines in a narrow panel (MathML itself never breaks a line).
"""

from __future__ import annotations

import re

import latex2mathml.converter

from app.course.lesson import Equation
from app.course.view import inert

__all__ = ["equation_markdown", "equation_parts", "escape", "latex_to_mathml"]


def escape(text: str) -> str:
    """``text`` made inert in markdown-with-HTML (:func:`app.course.view.inert`)."""
    return inert(text)


# latex2mathml writes a matrix's brackets as plain operators beside the table, which Chromium
# does not stretch; each bracketed table becomes its own row with stretchy fences.
_FENCES = (("&#x0005B;", "&#x0005D;"), ("&#x00028;", "&#x00029;"), ("&#x0007C;", "&#x0007C;"))
_FENCE = '<mo fence="true" stretchy="true" symmetric="true">{}</mo>'
# Fences stretch only in a font with an OpenType MATH table; the generic "math" family is not
# always one (Debian's chromium picks a text font), so the usual math fonts are named first.
_MATH_FONTS = "'Latin Modern Math', 'STIX Two Math', 'Cambria Math', 'DejaVu Math TeX Gyre', math"


def latex_to_mathml(latex: str, display: str = "block") -> str:
    """MathML for one LaTeX formula (``display`` is "block" or "inline")."""
    mathml = latex2mathml.converter.convert(latex, display=display)
    head, rest = mathml.split(">", 1)  # the <math ...> tag
    mathml = f'{head} style="font-family: {_MATH_FONTS}">{rest}'
    for left, right in _FENCES:
        mathml = mathml.replace(f"<mo>{left}</mo><mtable>", f"<mrow>{_FENCE.format(left)}<mtable>")
        mathml = mathml.replace(
            f"</mtable><mo>{right}</mo>", f"</mtable>{_FENCE.format(right)}</mrow>"
        )
    return mathml


_SPACES = ("quad", "qquad")  # the LaTeX spaces written between the parts of a display
# A part after a comma is a formula of its own only if it says something ("i = 1, 2" is one).
_RELATIONS = ("=", "<", ">", ":", "\\le", "\\ge", "\\in", "\\sim", "\\approx", "\\subset",
              "\\leftarrow", "\\rightarrow", "\\equiv")  # fmt: skip


def equation_parts(latex: str) -> list[str]:
    """``latex`` cut where a display may wrap: at each ``\\quad`` or ``\\qquad`` (dropped), and
    after a comma (kept) that ends a formula and starts another with a relation of its own;
    only outside any group, bracket or environment. Empty parts are dropped."""
    cuts: list[tuple[str, bool]] = []  # (part, whether it follows a comma)
    start = depth = i = 0
    after_comma = False
    while i < len(latex):
        ch = latex[i]
        if ch == "\\":
            word = re.match(r"[A-Za-z]+|.", latex[i + 1 :])
            name = word.group(0) if word else ""
            end = i + 1 + len(name)
            if name in ("begin", "end"):
                depth += 1 if name == "begin" else -1
                end = latex.index("}", end) + 1 if "}" in latex[end:] else len(latex)
            elif name in _SPACES and depth == 0:
                cuts.append((latex[start:i], after_comma))
                start, after_comma = end, False
            i = end  # a control symbol (\\{, \\,, \\|) is no group and no comma
            continue
        if ch in "{([":
            depth += 1
        elif ch in "})]":
            depth = max(0, depth - 1)
        elif ch == "," and depth == 0:
            cuts.append((latex[start : i + 1], after_comma))
            start, after_comma = i + 1, True
        i += 1
    cuts.append((latex[start:], after_comma))
    parts: list[str] = []
    for part, follows_comma in cuts:
        part = part.strip()
        if not part:
            continue
        if parts and follows_comma and not any(r in part for r in _RELATIONS):
            parts[-1] = f"{parts[-1]} {part}"  # the rest of a list: "i = 1, 2"
        else:
            parts.append(part)
    return parts


# The parts side by side, wrapping onto more lines when the panel is narrower than the
# display; a single part wider than the panel scrolls sideways instead of being cut.
_WRAP = (
    '<div style="display: flex; flex-wrap: wrap; justify-content: center; align-items: center;'
    " column-gap: 1em; row-gap: 0.3em; max-width: 100%; padding: 0.2em 0; overflow-x: auto;"
    ' overflow-y: hidden">{}</div>'
)


def equation_markdown(eq: Equation) -> str:
    """One equation as markdown: its tutorial number, the MathML (its parts wrapping in a
    narrow panel), and its caption."""
    caption = f"<br><small>{escape(eq.caption)}</small>" if eq.caption else ""
    parts = "".join(latex_to_mathml(part) for part in equation_parts(eq.latex))
    return f"**({escape(eq.number)})** {_WRAP.format(parts)}{caption}"
