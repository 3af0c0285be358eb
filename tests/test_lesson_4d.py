"""Lesson 4d-calibration-sensitivity: the sweep runs in the background and its steps can be done."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from lessons.s4d_calibration_sensitivity import LESSON, specs, stereo_errors


def _play(loop, limit: int = 100_000) -> None:
    for _ in range(limit):
        if not loop.step():
            return
    raise AssertionError("the sweep did not finish")


def test_the_sweep_fills_the_plot_and_step_one_ticks() -> None:
    params = LESSON.resolve({"points": 3, "max_error": 10.0})
    loop = LESSON.build(params)
    assert not LESSON.steps[0].done(loop, params)
    assert loop.view().metric == "press Play to run the sweep"
    _play(loop)
    assert LESSON.steps[0].done(loop, params)
    plot = loop.view().plots[0]
    eol, ecl, ibvs = (values for _, values, _ in plot.series)
    np.testing.assert_allclose(eol, [0.0, 5.0, 10.0], atol=0.05)
    assert max(ecl.max(), ibvs.max()) < 0.1
    assert loop.progress == (len(specs(params)), len(specs(params)))


def test_the_last_steps_are_done_by_their_try_this() -> None:
    params = LESSON.resolve({"error_kind": "mount rotation", "points": 3, "max_error": 2.0})
    loop = LESSON.build(params)
    _play(loop)
    assert LESSON.steps[2].done(loop, params)
    narrow = LESSON.resolve({"stereo_baseline_m": 0.1})
    assert LESSON.steps[3].done(LESSON.build(narrow), narrow)
    wide, _ = stereo_errors(1.5, 0.3)
    small, _ = stereo_errors(1.5, 0.1)
    assert 2.5 < small[1] / wide[1] < 3.5, "a third of the baseline triples the error"


def test_the_cli_draws_a_progress_bar() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "app", "run", LESSON.id, "--set", "points=3"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "sweep [" in out.stderr and "9/9" in out.stderr
    assert "PBVS EOL at 30 [mm]" in out.stdout
