"""Frame rate of the live camera image as one browser tab receives it, and the server's CPU.

The course is served in this process (:class:`~app.ui.server.Course` on a free port) and one
headless Chromium tab (Playwright, ``/usr/bin/chromium``, software WebGL) opens it. A
``MutationObserver`` injected into the page counts the changes of the ``src`` of the
camera-image ``<img>`` (the one under the label "camera image" in the control panel: viser
puts each new JPEG there as a fresh blob URL) and the ``load`` events of that element (frames
decoded), with the page's own clock; a ``requestAnimationFrame`` counter gives the rate at
which the page paints. Over the same window the server side reports ``Session.frames_sent``
per second, the loop's samples per second, and its CPU time: ``os.times()`` user + system of
this process (every thread: the lesson runner, viser's event loop; Chromium and the
Playwright driver are other processes, read separately from ``/proc``), divided by wall time
and given as a percentage of one core. The lesson (5d-resolved-rate) plays with a tolerance
of 1e-6 px and 20000 samples so that it does not converge during the window; it is measured
on the Panda at x1, then reset at x4, then on the ideal device at x1 (and x4 unless quick).
The figures depend on what else the machine runs (browser tests of someone else, say):
``machine_busy_percent_of_all_cores`` and ``other_cpu_percent_of_one_core`` tell that load.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import threading
import time
from pathlib import Path

from benchmarks.ibvs_steps import machine
from tools.chromium import CHROMIUM, launch

__all__ = ["Skipped", "print_table", "run"]

VIEWPORT = {"width": 1600, "height": 1000}
LONG_RUN = {"tolerance_px": 1e-6, "max_steps": 20000}  # no convergence inside the window
LESSON_ID = "5d-resolved-rate"  # the lesson measured: a camera image, an arm, plots
# (name, robot, speed); the first one gives the unsuffixed keys.
VARIANTS = (
    ("panda_x1", "panda", 1.0),
    ("panda_x4", "panda", 4.0),
    ("ideal_x1", "ideal", 1.0),
    ("ideal_x4", "ideal", 4.0),
)
QUICK_VARIANTS = ("panda_x1", "ideal_x1")
CLK_TCK = os.sysconf("SC_CLK_TCK")

# Installed once in the page: counters on the camera image, read and reset from Python.
PROBE_JS = """
() => {
  if (window.__camProbe) return true;
  const findImg = () => {
    for (const el of document.querySelectorAll("p, span, div, label")) {
      if (el.childElementCount === 0 && el.textContent.trim() === "camera image") {
        const img = el.parentElement && el.parentElement.querySelector("img");
        if (img) return img;
      }
    }
    return null;
  };
  const probe = {img: findImg(), src: 0, loads: 0, rafs: 0, stamps: [], t0: performance.now()};
  if (!probe.img) return false;
  const current = () => {
    if (!probe.img || !probe.img.isConnected) probe.img = findImg();
    return probe.img;
  };
  new MutationObserver((records) => {
    const img = current();
    for (const r of records) {
      if (r.target === img) { probe.src += 1; probe.stamps.push(performance.now()); }
    }
  }).observe(document.body, {subtree: true, attributes: true, attributeFilter: ["src"]});
  document.addEventListener("load", (e) => { if (e.target === current()) probe.loads += 1; },
                            true);
  const tick = () => { probe.rafs += 1; requestAnimationFrame(tick); };
  requestAnimationFrame(tick);
  probe.reset = () => {
    probe.src = 0; probe.loads = 0; probe.rafs = 0; probe.stamps = [];
    probe.t0 = performance.now();
  };
  probe.read = () => ({
    dt: (performance.now() - probe.t0) / 1000, src: probe.src, loads: probe.loads,
    rafs: probe.rafs, stamps: probe.stamps,
  });
  window.__camProbe = probe;
  return true;
}
"""


class Skipped(RuntimeError):
    """This benchmark cannot run here (no Chromium, no Playwright); the message says why.

    Raised rather than returned: :func:`run` returns numbers only, as ``vservo bench``
    prints every value with a float format.
    """


# --- CPU counters from /proc ------------------------------------------------------------
def _stat_fields(path: str) -> list[str] | None:
    try:
        text = Path(path).read_text()
    except OSError:  # the process or thread has gone
        return None
    return text[text.rfind(")") + 2 :].split()  # fields from 3 (state) on


def _ticks(fields: list[str]) -> int:
    return int(fields[11]) + int(fields[12])  # utime + stime (fields 14 and 15)


def _kind(pid: int) -> str:
    """Which part of the browser a descendant process is, from its command line."""
    try:
        # Chromium rewrites its process title: its arguments may be split by spaces.
        args = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").split()
    except OSError:
        return "browser"
    for arg in args:
        if arg.startswith(b"--type="):
            kind = arg[7:].decode(errors="replace")
            return {"gpu-process": "gpu", "renderer": "renderer"}.get(kind, "browser")
    return "driver" if args and args[0].endswith(b"node") else "browser"


def _descendant_cpu_s() -> dict[str, float]:
    """CPU seconds used so far by the live descendants of this process, by kind.

    Kinds: ``renderer`` (the page: JavaScript, React, layout), ``gpu`` (Chromium's GPU
    process, where software WebGL runs), ``browser`` (its main and utility processes) and
    ``driver`` (Playwright's node process).
    """
    parent: dict[int, int] = {}
    ticks: dict[int, int] = {}
    for entry in os.scandir("/proc"):
        if entry.name.isdigit():
            fields = _stat_fields(f"/proc/{entry.name}/stat")
            if fields:
                parent[int(entry.name)] = int(fields[1])
                ticks[int(entry.name)] = _ticks(fields)
    mine = {os.getpid()}
    totals = dict.fromkeys(("renderer", "gpu", "browser", "driver"), 0.0)
    grew = True
    while grew:
        grew = False
        for pid, ppid in parent.items():
            if ppid in mine and pid not in mine:
                mine.add(pid)
                totals[_kind(pid)] += ticks[pid] / CLK_TCK
                grew = True
    return totals


def _runner_thread_cpu_s() -> float:
    """CPU seconds of this process's lesson-runner threads (their names start vservo-runner)."""
    total = 0
    for thread in threading.enumerate():
        if thread.name.startswith("vservo-runner") and thread.native_id is not None:
            fields = _stat_fields(f"/proc/self/task/{thread.native_id}/stat")
            if fields:
                total += _ticks(fields)
    return total / CLK_TCK


def _machine_busy_idle() -> tuple[int, int]:
    """(busy, idle) jiffies of the whole machine, every core, from /proc/stat."""
    values = [int(v) for v in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    idle = values[3] + values[4]  # idle + iowait
    return sum(values[:8]) - idle, idle


def _counters(session) -> dict:
    t = os.times()
    busy, idle = _machine_busy_idle()
    return {
        "wall": time.perf_counter(),
        "server": t.user + t.system,
        "runner": _runner_thread_cpu_s(),
        "browser": _descendant_cpu_s(),
        "busy": busy,
        "idle": idle,
        "frames": session.frames_sent,
        "k": session.runner.loop.k,
    }


# --- the measurement --------------------------------------------------------------------
def _measure(page, session, window_s: float) -> dict:
    page.evaluate("() => window.__camProbe.reset()")
    start = _counters(session)
    page.wait_for_timeout(window_s * 1000)
    end = _counters(session)
    seen = page.evaluate("() => window.__camProbe.read()")
    wall = end["wall"] - start["wall"]
    cores = os.cpu_count() or 1
    busy = end["busy"] - start["busy"]
    idle = end["idle"] - start["idle"]
    machine_busy = 100.0 * busy / max(1, busy + idle)  # % of all cores
    server = 100.0 * (end["server"] - start["server"]) / wall
    parts = {k: 100.0 * (end["browser"][k] - start["browser"][k]) / wall for k in end["browser"]}
    browser = sum(parts.values())
    stamps = seen["stamps"]
    gaps = sorted(b - a for a, b in zip(stamps, stamps[1:], strict=False)) or [float("nan")]
    return {
        "image_plane_fps_browser": seen["src"] / seen["dt"],
        "image_plane_decoded_fps_browser": seen["loads"] / seen["dt"],
        "image_plane_fps_server": (end["frames"] - start["frames"]) / wall,
        "image_plane_gap_ms_median": gaps[len(gaps) // 2],
        "image_plane_gap_ms_max": gaps[-1],
        "page_paint_fps": seen["rafs"] / seen["dt"],
        "loop_samples_per_s": (end["k"] - start["k"]) / wall,
        "server_cpu_percent_of_one_core": server,
        "runner_thread_cpu_percent_of_one_core": 100.0 * (end["runner"] - start["runner"]) / wall,
        "browser_cpu_percent_of_one_core": browser,
        "browser_renderer_cpu_percent_of_one_core": parts["renderer"],
        "browser_gpu_process_cpu_percent_of_one_core": parts["gpu"],
        "machine_busy_percent_of_all_cores": machine_busy,
        "other_cpu_percent_of_one_core": max(0.0, machine_busy * cores - server - browser),
        "run_stopped_in_window": float(session.runner.loop.stopped),
    }


def _wait_for(predicate, page, timeout_s: float, what: str):
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f"no {what} within {timeout_s:.0f} s")
        page.wait_for_timeout(100)


def run(quick: bool = False) -> dict:
    """Measure every variant; flat numeric keys (those of panda_x1 also unsuffixed).

    Raises :class:`Skipped` when Chromium or Playwright is missing.
    """
    if not CHROMIUM.is_file() or not os.access(CHROMIUM, os.X_OK):
        raise Skipped(f"no Chromium at {CHROMIUM}: the browser benchmark needs it")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise Skipped("Playwright is not installed (pip install -e '.[test]')") from None
    from app.ui.server import Course

    window_s, warmup_s = (3.0, 1.0) if quick else (6.0, 1.5)
    variants = [v for v in VARIANTS if not quick or v[0] in QUICK_VARIANTS]
    results: dict[str, float] = {"cpus": float(os.cpu_count() or 1)}
    t_start = time.perf_counter()
    course = Course(port=0, lesson_id=LESSON_ID)
    try:
        with tempfile.TemporaryDirectory(prefix="vservo-bench-") as profile, sync_playwright() as p:
            context = launch(p, profile, viewport=VIEWPORT)
            try:
                page = context.pages[0] if context.pages else context.new_page()
                page.goto(course.url)
                page.get_by_text("Step 1 of", exact=False).wait_for(timeout=60000)
                session = _wait_for(
                    lambda: next(iter(course.sessions.values()), None), page, 30, "session"
                )
                _wait_for(lambda: page.evaluate(PROBE_JS), page, 30, "camera image in the page")
                results["page_ready_s"] = time.perf_counter() - t_start
                runner = session.runner
                for name, value in LONG_RUN.items():
                    runner.set_param(name, value)
                for name, robot, speed in variants:
                    if runner.params["robot"] != robot:
                        runner.set_param("robot", robot)  # a start parameter: a new run
                    else:
                        runner.reset()
                    runner.set_speed(speed)
                    runner.play()
                    page.wait_for_timeout(warmup_s * 1000)
                    figures = _measure(page, session, window_s)
                    for key, value in figures.items():
                        results[f"{key}_{name}"] = value
                        if name == VARIANTS[0][0]:
                            results[key] = value
                runner.pause()
            finally:
                context.close()
    finally:
        course.stop()
    results["total_s"] = time.perf_counter() - t_start
    return results


TABLE_ROWS = (
    ("image_plane_fps_browser", "image src changes/s in the page"),
    ("image_plane_decoded_fps_browser", "image load events/s in the page"),
    ("image_plane_fps_server", "frames_sent/s on the server"),
    ("image_plane_gap_ms_median", "median gap between images [ms]"),
    ("image_plane_gap_ms_max", "longest gap between images [ms]"),
    ("page_paint_fps", "page animation frames/s (3D view)"),
    ("loop_samples_per_s", "loop samples/s"),
    ("server_cpu_percent_of_one_core", "server CPU [% of one core]"),
    ("runner_thread_cpu_percent_of_one_core", "  of which runner thread [%]"),
    ("browser_cpu_percent_of_one_core", "Chromium + driver CPU [%]"),
    ("browser_renderer_cpu_percent_of_one_core", "  of which the page (renderer) [%]"),
    ("browser_gpu_process_cpu_percent_of_one_core", "  of which GPU process (WebGL) [%]"),
    ("other_cpu_percent_of_one_core", "rest of the machine CPU [%]"),
    ("machine_busy_percent_of_all_cores", "machine busy [% of all cores]"),
    ("run_stopped_in_window", "run stopped in window (0/1)"),
)


def print_table(results: dict, info: dict) -> None:
    names = [v[0] for v in VARIANTS if f"image_plane_fps_browser_{v[0]}" in results]
    print("vservo course_fps: one headless Chromium tab on the course, lesson 5d-resolved-rate")
    print("  " + ", ".join(f"{k} {v}" for k, v in info.items()))
    print(
        f"  page ready after {results['page_ready_s']:.1f} s, whole run {results['total_s']:.1f} s"
    )
    width = max(len(label) for _, label in TABLE_ROWS)
    print("  " + " " * width + "".join(f"{n:>10}" for n in names))
    for key, label in TABLE_ROWS:
        cells = "".join(f"{results[f'{key}_{n}']:10.1f}" for n in names)
        print(f"  {label:<{width}}{cells}")
    print(
        "  notes: the loop samples every 40 ms (25/s at x1) and the runner sends at most 30"
        " images/s;\n  viser's client applies what it receives inside its 3D render loop, so"
        " the page cannot show more\n  images per second than it paints frames; CPU shares"
        " depend on whatever else runs on this\n  machine (the 'rest of the machine' row)."
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.course_fps", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="shorter windows, two variants")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    args = parser.parse_args(argv)
    try:
        results = run(quick=args.quick)
    except Skipped as why:
        print(f"course_fps: skipped: {why}")
        return 0
    info = machine()
    if args.json:
        print(json.dumps({**results, "machine": info}))
    else:
        print_table(results, info)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
