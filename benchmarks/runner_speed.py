"""Simulated seconds per wall second of a :class:`~app.course.runner.LessonRunner`, no browser.

Each case starts a runner on a lesson with a sink that does what a browser tab's session
costs the runner's thread at least: the view is built in ``snapshot()`` (the camera images
with their overlays, the plots' arrays, the 3D items) and each image panel is encoded as
JPEG (viser does that for every image it sends). The runner plays at x1, then at x4 (a new
run each), for ``window_s`` of wall time or until the run stops; the figure is the run's
simulated time over the wall time it took (``achieved``), next to the speed asked. The
machine is shared (2 cores): ``best_of`` repeats and the best is kept.

Cases: 5d on the Panda and on the ideal device, 5f (two loops side by side), and
3-architectures with the direct structure at a 100 Hz camera (its joint dynamics at 1 kHz).
"""

from __future__ import annotations

import argparse
import json
import time

import cv2

from app.course.lesson import get_lesson
from app.course.runner import LessonRunner, Snapshot

__all__ = ["CASES", "measure", "run"]

NO_END = {"tolerance_px": 1e-6, "max_steps": 20000}  # runs that do not converge in the window
# (name, lesson id, parameter values)
CASES = (
    ("5d_panda", "5d-resolved-rate", {"robot": "panda", **NO_END}),
    ("5d_ideal", "5d-resolved-rate", {"robot": "ideal", **NO_END}),
    ("5f", "5f-ibvs-vs-pbvs", {"tolerance_mm": 1e-6, **NO_END}),
    ("3arch_direct_100hz", "3-architectures", {"structure": "direct", "camera_rate_hz": 100.0}),
)
SPEEDS = (1.0, 4.0)


class JpegSink:
    """Takes snapshots as a session would: encodes every image panel of the view as JPEG."""

    def __init__(self):
        self.views = 0
        self.jpeg_bytes = 0

    def __call__(self, snap: Snapshot) -> None:
        for panel in snap.view.images:
            _, data = cv2.imencode(".jpg", panel.image_rgb[:, :, ::-1])
            self.jpeg_bytes += len(data)
        self.views += 1


def measure(lesson_id: str, values: dict, speed: float, window_s: float) -> dict:
    """One run at ``speed`` for ``window_s`` of wall time (or until it stops)."""
    sink = JpegSink()
    runner = LessonRunner(get_lesson(lesson_id), values, sink=sink)
    try:
        runner.set_speed(speed)
        t0 = time.perf_counter()
        runner.play()
        end = t0 + window_s
        while time.perf_counter() < end and not runner.loop.stopped:
            time.sleep(0.02)
        runner.pause()
        wall = time.perf_counter() - t0
        with runner.lock:
            simulated = runner.loop.t
            stopped = runner.loop.stop_reason
        status = runner.snapshot().status()
    finally:
        runner.close()
    return {
        "simulated_s": simulated,
        "wall_s": wall,
        "achieved": simulated / wall,
        "views_per_s": sink.views / wall,
        "stopped": stopped or "",
        "status": status,
    }


def run(window_s: float = 6.0, best_of: int = 3, cases=CASES, speeds=SPEEDS) -> dict:
    """The best ``achieved`` of ``best_of`` runs of every case at every speed."""
    results: dict[str, dict] = {}
    for name, lesson_id, values in cases:
        for speed in speeds:
            tries = [measure(lesson_id, values, speed, window_s) for _ in range(best_of)]
            best = max(tries, key=lambda r: r["achieved"])
            best["all_achieved"] = [round(r["achieved"], 3) for r in tries]
            results[f"{name}_x{speed:g}"] = best
    return results


def print_table(results: dict) -> None:
    print("vservo runner_speed: simulated seconds per wall second (best of the tries)")
    print(f"  {'case':<26}{'achieved':>9}{'views/s':>9}  tries            stopped")
    for key, r in results.items():
        tries = ", ".join(f"{a:.2f}" for a in r["all_achieved"])
        print(f"  {key:<26}{r['achieved']:9.2f}{r['views_per_s']:9.1f}  {tries:<17}{r['stopped']}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.runner_speed", description=__doc__)
    parser.add_argument("--window", type=float, default=6.0, help="wall seconds per run")
    parser.add_argument("--best-of", type=int, default=3)
    parser.add_argument("--case", action="append", help="only these cases (by name)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    cases = [c for c in CASES if not args.case or c[0] in args.case]
    results = run(args.window, args.best_of, cases)
    if args.json:
        print(json.dumps(results))
    else:
        print_table(results)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
