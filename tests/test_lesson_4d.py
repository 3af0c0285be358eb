"""Lesson 4d-calibration-sensitivity: the sweep runs in the background and its steps can be done."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from lessons.s4d_calibration_sensitivity import LESSON, specs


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


def test_the_cli_draws_a_progress_bar() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "app", "run", LESSON.id, "--set", "points=3"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "sweep [" in out.stderr and "9/9" in out.stderr
    assert "PBVS EOL at 30 [mm]" in out.stdout
