"""One edge window of Section VI-A, timed, and its accuracy on the same images.

The tutorial: "localizing a 20 pixel long edge using a Prewitt-style mask 15 pixels wide
searching +/-10 pixels and +/-15 degrees takes 1.5 ms on a Sun Sparc II workstation". Here:
:meth:`app.tracking.edges.EdgeWindow.locate` with those settings (a 20 x 43 px window: the
search range, the mask, the diagonals' shift), on 640 x 480 8-bit images of a straight step
edge (contrast 100 grey levels, Gaussian noise sigma 2, area-exact anti-aliasing) at random
angles and sub-pixel positions, the window's prior up to 5 px and 3 deg off the truth.

Figures (times are medians over the images of the mean of ``number`` calls, in us):

* ``edge_window_us``: one window, acquisition (bilinear, float64) + the three aggregate
  curves (one matrix-vector product) + the peaks and the update (the goal: under 50 us);
* ``edge_window_us_float64``: the same on the image converted to float64 beforehand;
* ``edge_window_literal_us``: the same with the literal steps (row correlation, then the
  column and diagonal sums), for comparison;
* ``window_acquire_us``: :func:`app.tracking.window.acquire` of the same 20 x 43 window (the
  shared module the tracker's own acquisition is tested equal to);
* ``segment_update_us_5sites``: one :meth:`EdgeSegmentTracker.update` of a 100 px segment
  (5 windows and the Tukey fit);
* accuracy of one pass on the same images: ``position_err_px_max`` / ``_rms`` (the updated
  window centre's distance from the true line) and ``angle_err_deg_max`` / ``_rms``; and
  of the segment (``segment_position_err_px_max``, ``segment_angle_err_deg_max``).
"""

from __future__ import annotations

import math
import time

import numpy as np

import benchmarks
from app.imaging.edge_images import step_edge_image
from app.tracking.edges import EdgeSegmentTracker, EdgeSettings, EdgeWindow
from app.tracking.window import acquire, rotation

__all__ = ["print_table", "run"]

SHAPE = (480, 640)
CONTRAST = 100.0  # [grey levels]
NOISE = 2.0  # [grey levels]
TILT_DEG = 3.0  # the prior's angle error, at most
OFFSET_PX = 5.0  # the prior's distance from the edge, at most


def _cases(n: int, seed: int = 0):
    """``n`` (image, prior centre, prior theta, true rho, true theta)."""
    rng = np.random.default_rng(seed)
    centre = np.array([SHAPE[1] / 2, SHAPE[0] / 2])
    out = []
    for k in range(n):
        theta = rng.uniform(-math.pi, math.pi)
        normal = np.array([math.cos(theta), math.sin(theta)])
        rho = float(normal @ centre) + rng.uniform(-OFFSET_PX, OFFSET_PX)
        image = step_edge_image(SHAPE, rho, theta, dark=60.0, contrast=CONTRAST,
                                noise_sigma=NOISE, seed=k, quantise=True)  # fmt: skip
        prior = theta + math.radians(rng.uniform(-TILT_DEG, TILT_DEG))
        c = centre + rng.uniform(-3.0, 3.0) * np.array([-normal[1], normal[0]])
        out.append((image, c, prior, rho, theta))
    return out


def _per_call_us(fn, number: int, repeat: int) -> float:
    fn()
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best * 1e6


def _literal(win: EdgeWindow, image, centre, theta):
    pixels = acquire(image, centre, win.shape, rotation(theta)).pixels
    return win.interpret(win.curves(pixels), np.asarray(centre, dtype=float), theta, pixels)


def _segment_cases(n: int, seed: int = 1):
    rng = np.random.default_rng(seed)
    centre = np.array([SHAPE[1] / 2, SHAPE[0] / 2])
    out = []
    for k in range(n):
        theta = rng.uniform(-math.pi, math.pi)
        normal = np.array([math.cos(theta), math.sin(theta)])
        along = np.array([-normal[1], normal[0]])
        rho = float(normal @ centre) + rng.uniform(-0.5, 0.5)
        image = step_edge_image(SHAPE, rho, theta, dark=60.0, contrast=CONTRAST,
                                noise_sigma=NOISE, seed=1000 + k, quantise=True)  # fmt: skip
        shift = rng.uniform(-3.0, 3.0) * normal
        ends = (centre + shift - 50.0 * along, centre + shift + 50.0 * along)
        out.append((image, ends, rho, theta))
    return out


def run(quick: bool = False) -> dict:
    """The figures (see the module's docstring); ``quick``: fewer images and calls."""
    n_images, number, repeat = (8, 100, 3) if quick else (30, 400, 5)
    win = EdgeWindow(20, 15, 10, 15.0)
    cases = _cases(n_images)
    fast, fast64, literal, acq, pos, ang = [], [], [], [], [], []
    for image, c, prior, rho, theta in cases:
        fast.append(_per_call_us(lambda: win.locate(image, c, prior), number, repeat))  # noqa: B023
        image64 = image.astype(np.float64)
        fast64.append(_per_call_us(lambda: win.locate(image64, c, prior), number, repeat))  # noqa: B023
        literal.append(_per_call_us(lambda: _literal(win, image, c, prior), number // 4, repeat))  # noqa: B023
        R = rotation(prior)
        acq.append(_per_call_us(lambda: acquire(image, c, win.shape, R), number // 4, repeat))  # noqa: B023
        fit = win.locate(image, c, prior)
        ref = _literal(win, image, c, prior)
        assert np.allclose(fit.centre, ref.centre, atol=1e-9), "fast and literal disagree"
        pos.append(float(np.array([math.cos(theta), math.sin(theta)]) @ fit.centre - rho))
        ang.append(math.degrees(math.remainder(fit.theta_rad - theta, 2 * math.pi)))
    seg_us, seg_pos, seg_ang = [], [], []
    for image, ends, rho, theta in _segment_cases(max(4, n_images // 3)):
        tracker = EdgeSegmentTracker(image, ends, EdgeSettings())
        tracker.update(image)  # lock on; then time the update of a tracked segment
        seg_us.append(_per_call_us(lambda: tracker.update(image), number // 10, repeat))  # noqa: B023
        result = tracker.update(image)
        normal = np.array([math.cos(theta), math.sin(theta)])
        seg_pos.append(float(np.abs(result.ends @ normal - rho).max()))
        seg_ang.append(abs(math.degrees(math.remainder(result.theta_rad - theta, math.pi))))
    pos, ang = np.abs(pos), np.abs(ang)
    return {
        "edge_window_us": float(np.median(fast)),
        "edge_window_us_p90": float(np.percentile(fast, 90)),
        "edge_window_us_float64": float(np.median(fast64)),
        "edge_window_literal_us": float(np.median(literal)),
        "window_acquire_us": float(np.median(acq)),
        "segment_update_us_5sites": float(np.median(seg_us)),
        "position_err_px_max": float(pos.max()),
        "position_err_px_rms": float(np.sqrt(np.mean(pos**2))),
        "angle_err_deg_max": float(ang.max()),
        "angle_err_deg_rms": float(np.sqrt(np.mean(ang**2))),
        "segment_position_err_px_max": float(max(seg_pos)),
        "segment_angle_err_deg_max": float(max(seg_ang)),
        "images": n_images,
        "conditions": (
            f"{SHAPE[1]}x{SHAPE[0]} uint8, step contrast {CONTRAST:g}, noise sigma {NOISE:g}, "
            f"prior within {OFFSET_PX:g} px and {TILT_DEG:g} deg; one pass"
        ),
    }


def print_table(figures: dict) -> None:
    """The figures as the ``vservo bench`` table."""
    f = figures
    print("vservo bench edge window (VI-A): 20 px long, 15 px mask, +/-10 px, +/-15 deg")
    print(f"  on {f['images']} images: {f['conditions']}")
    rows = (
        ("edge_window_us", f"{f['edge_window_us']:.1f}",
         f"median (p90 {f['edge_window_us_p90']:.1f}); tutorial: 1500 on a SPARC II; goal < 50"),
        ("edge_window_us_float64", f"{f['edge_window_us_float64']:.1f}",
         "the same on a float64 image (no conversion of the samples)"),
        ("edge_window_literal_us", f"{f['edge_window_literal_us']:.1f}",
         "the literal row correlation and sums, same answer"),
        ("window_acquire_us", f"{f['window_acquire_us']:.1f}",
         "app.tracking.window.acquire of the same window"),
        ("segment_update_us_5sites", f"{f['segment_update_us_5sites']:.1f}",
         "5 windows and the Tukey line fit"),
        ("position_err_px", f"{f['position_err_px_max']:.3f}",
         f"max of one pass (rms {f['position_err_px_rms']:.3f})"),
        ("angle_err_deg", f"{f['angle_err_deg_max']:.2f}",
         f"max of one pass (rms {f['angle_err_deg_rms']:.2f}): a pass leaves ~1/3 of the tilt"),
        ("segment_position_err_px", f"{f['segment_position_err_px_max']:.3f}",
         "max over the segment's ends, 100 px segment"),
        ("segment_angle_err_deg", f"{f['segment_angle_err_deg_max']:.3f}", "max"),
    )  # fmt: skip
    for name, value, note in rows:
        print(f"  {name:<28}{value:>10}  {note}")


if __name__ == "__main__":
    raise SystemExit(benchmarks.main(__spec__.name, __doc__, run, print_table))
