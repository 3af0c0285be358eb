"""Text for viser's markdown: equations as MathML, and escaping of anything not ours.

viser's markdown renders raw HTML and has no LaTeX: equations are converted to MathML
(which Chromium renders), and every string that is not a trusted literal goes through
:func:`escape` first.
"""

from __future__ import annotations

import html

import latex2mathml.converter

from app.course.lesson import Equation

__all__ = ["equation_markdown", "escape", "latex_to_mathml"]


def escape(text: str) -> str:
    """``text`` made inert in markdown-with-HTML: markdown specials backslashed, HTML escaped.

    In this order, so that the entities HTML escaping makes (``&#x27;``) stay intact.
    """
    out = str(text)
    for ch in "\\`*_{}[]()#+-!|~":  # (">" and "<" become entities below)
        out = out.replace(ch, "\\" + ch)
    return html.escape(out, quote=True)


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


def equation_markdown(eq: Equation) -> str:
    """One equation as markdown: its tutorial number, the MathML, and its caption."""
    caption = f"<br><small>{escape(eq.caption)}</small>" if eq.caption else ""
    return f"**({escape(eq.number)})** {latex_to_mathml(eq.latex)}{caption}"
