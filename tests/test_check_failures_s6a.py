"""The checks of lesson 6a can fail: each is fed a plausible bug in what it relies on (no
sub-pixel peak, the update turning the wrong way, a distractor not drawn, a fit that rejects
nothing) and must fail, naming the sub-claim that breaks."""

from __future__ import annotations

from app.course.lesson import get_lesson
from app.tracking import edges, line_fit
from lessons.s6a_edge_tracking import scene

LESSON = get_lesson("6a-edge-tracking")


def _whole_pixel_peaks(rows, zero):
    """Each curve's maximum at its sample: no parabola, so no sub-pixel position."""
    out = []
    for row in rows:
        k = row.index(max(row[1:-1]), 1)
        out.append((float(k - zero), row[k]))
    return out


def test_accuracy_fails_without_the_sub_pixel_peak(monkeypatch, check_fails) -> None:
    monkeypatch.setattr(edges, "_peaks", _whole_pixel_peaks)
    check_fails(LESSON, "edge-within-a-tenth-of-a-pixel-and-a-degree", "still-offset",
                "moving-offset")  # fmt: skip


def test_accuracy_fails_when_the_window_turns_the_wrong_way(monkeypatch, check_fails) -> None:
    """The update with the sign of dtheta flipped (theta+ = theta- + phi)."""
    interpret = edges.EdgeWindow.interpret

    def flipped(self, curves, centre, theta_rad, pixels=None):
        fit = interpret(self, curves, centre, theta_rad, pixels)
        fit.theta_rad = theta_rad - fit.dtheta_rad
        return fit

    monkeypatch.setattr(edges.EdgeWindow, "interpret", flipped)
    check_fails(LESSON, "edge-within-a-tenth-of-a-pixel-and-a-degree", "still-angle",
                "moving-angle")  # fmt: skip


def test_mistracking_fails_when_the_distractor_is_not_drawn(monkeypatch, check_fails) -> None:
    monkeypatch.setattr(scene, "DISTRACTOR_GREY", 0.0)
    check_fails(LESSON, "distracting-edge-causes-mistracking", "distracted",
                "wider-range-distracted")  # fmt: skip


def test_the_robust_fit_check_fails_when_nothing_is_rejected(monkeypatch, check_fails) -> None:
    """Weights of 1 for every site: the M-estimator is least squares in disguise."""
    monkeypatch.setattr(line_fit, "_weights", lambda u, loss, c: u * 0.0 + 1.0)
    check_fails(LESSON, "robust-fit-rejects-a-short-distractor", "robust-offset",
                "captured-sites-rejected")  # fmt: skip
