"""The Checks tab's text: a failure names its sub-claims; computed text is escaped."""

from __future__ import annotations

from app.course.lesson import Claim
from app.ui.checks_panel import check_markdown


def test_a_failed_check_names_what_broke_and_escapes_its_text() -> None:
    text = check_markdown(
        "k-ratio", "the <b>error</b> falls", False, "ratio 0.9 (not 0.98)",
        (Claim.below("K0.5-ratio", 0.02, 4e-4),), 0.5,
    )  # fmt: skip
    assert text.startswith("**✗ FAIL** · k\\-ratio (0.50 s)")
    assert "<b>" not in text and "&lt;b&gt;" in text
    assert "not met: K0.5\\-ratio: 0.02 \\(&lt; 0.0004\\)" in text
