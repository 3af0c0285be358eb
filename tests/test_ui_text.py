"""Equations become MathML and user text is escaped before it reaches viser's markdown."""

from __future__ import annotations

import numpy as np
import pytest

from app.core import geometry as geo
from app.course.lesson import all_lessons
from app.ui.convert import wxyz_position
from app.ui.text import equation_markdown, escape

EQUATIONS = [
    pytest.param(eq, id=f"{lesson.id}/({eq.number})")
    for lesson in all_lessons().values()
    for eq in lesson.equations
]


@pytest.mark.parametrize("eq", EQUATIONS)
def test_every_lesson_equation_renders_as_mathml(eq) -> None:
    md = equation_markdown(eq)
    assert f"**({escape(eq.number)})**" in md
    assert '<math xmlns="http://www.w3.org/1998/Math/MathML" display="block" style=' in md
    assert "\\" not in md.split("<math", 1)[1].split("</math>")[0], "LaTeX left unconverted"


def test_escape_makes_html_and_markdown_inert() -> None:
    hostile = '<img src=x onerror="alert(1)"> **bold** [link](javascript:x)'
    out = escape(hostile)
    assert "<" not in out and ">" not in out and '"' not in out
    assert "\\*\\*bold\\*\\*" in out and "\\[link\\]" in out


def test_quaternion_order_is_wxyz() -> None:
    T = geo.make_pose(geo.rotation_xyz(0.0, 0.0, np.pi / 2), [1.0, 2.0, 3.0])
    wxyz, position = wxyz_position(T)
    c = np.cos(np.pi / 4)
    np.testing.assert_allclose(wxyz, [c, 0.0, 0.0, c], atol=1e-15)
    np.testing.assert_allclose(position, [1.0, 2.0, 3.0])
    rng = np.random.default_rng(0)
    for _ in range(10):
        R = geo.angle_axis_to_rotation(rng.normal(size=3))
        w, x, y, z = wxyz_position(geo.make_pose(R))[0]
        R_back = np.array([
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ])  # fmt: skip
        np.testing.assert_allclose(R_back, R, atol=1e-12)


def test_matrix_brackets_are_stretchy_fences_around_their_own_row() -> None:
    import xml.etree.ElementTree as ET

    from app.ui.text import latex_to_mathml

    mathml = latex_to_mathml(
        r"\begin{bmatrix} u \\ v \end{bmatrix} = \begin{pmatrix} 1 & 0 \end{pmatrix}"
    )
    root = ET.fromstring(mathml)  # still well-formed XML
    ns = "{http://www.w3.org/1998/Math/MathML}"
    fences = [mo for mo in root.iter(f"{ns}mo") if mo.get("stretchy") == "true"]
    assert [mo.text for mo in fences] == ["[", "]", "(", ")"]
    for row in root.iter(f"{ns}mrow"):
        kids = list(row)
        if kids and kids[0].get("fence") == "true":
            assert [k.tag for k in kids] == [f"{ns}mo", f"{ns}mtable", f"{ns}mo"]
    # Fences stretch only in a font with a MATH table: one is named before the generic family
    # (seen: without it Debian's chromium drew 1-line brackets around 3-line columns).
    families = [f.strip(" '") for f in root.get("style").split(":", 1)[1].split(",")]
    assert "DejaVu Math TeX Gyre" in families and families[-1] == "math"


def test_escaped_text_keeps_its_quotes_as_entities() -> None:
    out = escape("start='<b>1,2</b>' # \"q\"")
    assert "&#x27;" in out and "&quot;" in out and "&lt;b&gt;" in out
    assert "&\\#" not in out, "an entity broken by markdown escaping shows up as text"


def test_a_wide_display_is_cut_into_parts_that_wrap() -> None:
    """5c's (53): four null-space vectors and s, each its own formula, wrapping in a narrow
    panel; nothing of the LaTeX is lost but the spaces between the parts."""
    from app.ui.text import equation_parts

    lesson = next(lesson for lesson in all_lessons().values() if lesson.id.startswith("5c-"))
    (eq,) = [eq for eq in lesson.equations if eq.number == "53"]
    parts = equation_parts(eq.latex)
    assert [p.split("=")[0].strip() for p in parts] == ["n_1", "n_2", "n_3", "n_4", "s"]
    assert "".join(parts).replace(" ", "") == eq.latex.replace(" ", "")
    md = equation_markdown(eq)
    assert "flex-wrap: wrap" in md and md.count("<math") == 5
    assert "overflow-x: auto" in md, "a part wider than the panel scrolls, it is not cut"


@pytest.mark.parametrize(
    ("latex", "parts"),
    [
        (r"a = 1, \quad b = 2", ["a = 1,", "b = 2"]),
        (r"a = 1 \qquad b = 2", ["a = 1", "b = 2"]),
        (r"A_i P = b_i, i = 1, 2", ["A_i P = b_i,", "i = 1, 2"]),  # a list stays whole
        (r"\pi(x,y,z) = \sum_{x,y} I(x,y)", [r"\pi(x,y,z) = \sum_{x,y} I(x,y)"]),
        (
            r"M = \begin{bmatrix} a, b \\ c \end{bmatrix}, N = 0",
            [r"M = \begin{bmatrix} a, b \\ c \end{bmatrix},", "N = 0"],
        ),
        (r"x = a\,b, \{y\} = 1", [r"x = a\,b,", r"\{y\} = 1"]),  # \, and \{ are no cut
        (r"\dot x = T_x", [r"\dot x = T_x"]),
    ],
)
def test_equation_parts(latex, parts) -> None:
    from app.ui.text import equation_parts

    assert equation_parts(latex) == parts
