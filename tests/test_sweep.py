"""Sweeps: parallel runs give the numbers of sequential runs, in order, with progress."""

from __future__ import annotations

import time

from app.course.lesson import get_lesson
from app.sim.sweep import Sweep, run_sweep


def converge_with_focal_error(focal_error: float) -> dict:
    """A point of a sweep: 5d on the ideal device with a focal-length error."""
    trace = get_lesson("5d-resolved-rate").run(
        robot="ideal", focal_error=focal_error, tolerance_px=0.01
    )
    m = trace.metrics()
    return {"steps": m["steps"], "final_position_error_mm": m["final_position_error_mm"]}


def fails_on_negative(x: float) -> dict:
    if x < 0:
        raise ValueError("negative")
    return {"x": x}


def test_parallel_equals_sequential_and_keeps_the_order() -> None:
    values = [0.0, 0.2, -0.2, 0.1]
    seen = []
    parallel = run_sweep(converge_with_focal_error, values, workers=2,
                         progress=lambda done, total: seen.append((done, total)))  # fmt: skip
    sequential = [converge_with_focal_error(v) for v in values]
    assert parallel == sequential
    assert seen[-1] == (4, 4) and all(
        a <= b for (a, _), (b, _) in zip(seen, seen[1:], strict=False)
    )
    # The focal error changes the path, not the end (V-D): different step counts, same goal.
    assert len({r["steps"] for r in parallel}) > 1
    assert max(r["final_position_error_mm"] for r in parallel) < 0.1


def test_a_failing_point_is_reported_and_the_rest_arrive() -> None:
    results = run_sweep(fails_on_negative, [1.0, -1.0, 2.0], workers=2)
    assert results[0] == {"x": 1.0} and results[2] == {"x": 2.0}
    assert results[1] == {"error": "ValueError: negative"}


def test_a_background_sweep_reports_progress_and_can_be_closed() -> None:
    sweep = Sweep(converge_with_focal_error, [0.0] * 6, workers=2)
    try:
        assert sweep.total == 6 and 0 <= sweep.done <= 6
        t0 = time.monotonic()
        while sweep.done < 1 and time.monotonic() - t0 < 60:
            time.sleep(0.05)
        assert sweep.done >= 1
    finally:
        sweep.close()
    empty = Sweep(fails_on_negative, [])
    assert empty.finished and empty.results() == []
