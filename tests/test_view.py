"""app/course/view.py's readout helpers."""

from __future__ import annotations

import numpy as np

from app.course.view import SCREW_COLUMNS, markdown_matrix


def test_a_matrix_table_has_its_column_names_and_signed_numbers() -> None:
    table = markdown_matrix(np.array([[1.0, -0.5, 0, 0, 0, 2e-4]]), 3, SCREW_COLUMNS).split("\n")
    assert table[0] == "| Tx | Ty | Tz | ωx | ωy | ωz |"
    assert table[1] == "|" + "---|" * 6
    assert table[2] == "| +1.000 | -0.500 | +0.000 | +0.000 | +0.000 | +0.000 |"
    assert markdown_matrix(np.eye(2)).split("\n")[0] == "|  |  |"  # no names: an empty header


def test_inert_text_cannot_become_markup() -> None:
    """A path from the command line shown in a readout (vservo serve --video PATH)."""
    from app.course.view import inert

    text = inert("/data/<script>alert(1)</script>/a_b*[x](y).%04d.png")
    assert "<" not in text and ">" not in text and "\\_" in text and "\\[" in text
