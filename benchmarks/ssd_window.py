"""One continuous SSD update of a 32 x 32 window (tutorial VI-B, eq 64) against OpenCV's
pyramidal Lucas-Kanade on the same images, and the accuracy of both against the truth.

The images: a band-limited random texture (app/imaging/texture_images.py) translating by
(0.37, -0.23) px per frame, 240 x 320, 8-bit, with 1 grey level of noise; the truth is exact.
Both trackers register the first frame's window into every frame, each starting from its own
previous answer:

* ``ssd_update_us_32``: one :meth:`SsdTracker.update` (translation, one level, inverse
  compositional with central differences): the window acquired (bilinear), the residual, the
  precomputed steepest-descent images and inverse normal matrix of (64) applied, repeated until
  an update moves the window less than 0.01 px (``ssd_iterations`` on average), then the
  residual check and the result. The Hessian and steepest-descent images are made once, with the
  template (inverse composition allows it); ``ssd_one_step_us_32``: the tutorial's single solve
  of (64) per image (``iterations=1``).
* ``lk_opencv_us_32``: ``cv2.calcOpticalFlowPyrLK`` for one point, ``winSize=(32, 32)``,
  ``maxLevel=0``, from its previous answer (``OPTFLOW_USE_INITIAL_FLOW``), OpenCV's default
  criteria (30 iterations or 0.01 px), called with the two images as a user calls it (it then
  differentiates the whole first image on every call: OpenCV's Python binding takes no
  prebuilt pyramid); ``lk_opencv_crop_us_32`` given only 48 x 48 crops about the point (the
  first once, the next about its guess, cut in the timing), which leaves it little to
  differentiate beyond the window: the fairer counterpart of our precomputed template.
* accuracy: mean and largest error against the truth [px] over the frames, both trackers.

Times are medians over passes of the mean per call, on a shared machine (2 cores): noisy.
"""

from __future__ import annotations

import time

import cv2
import numpy as np

import benchmarks
from app.imaging.texture_images import Texture, translating
from app.tracking.ssd import SsdSettings, SsdTracker

__all__ = ["print_table", "run"]

SHAPE = (240, 320)
RECT = (144.0, 104.0, 32, 32)  # the window in the first frame: centred at (159.5, 119.5)
VELOCITY = (0.37, -0.23)  # [px/frame]
LK_CROP_PX = 48  # the side of the crops OpenCV is also given (the window and 8 px all round)


def _images(frames: int):
    return translating(Texture.random(7), SHAPE, RECT, VELOCITY, frames, noise_sd=1.0, seed=1)


def _time_tracker(seq, settings: SsdSettings, passes: int):
    """Median over passes of the mean update time [us], the errors [px] and iterations."""
    per_pass, errors, iterations = [], [], []
    for p in range(passes):
        tracker = SsdTracker(seq.frames[0], seq.rect, settings)
        spent = 0.0
        for k in range(1, len(seq)):
            t0 = time.perf_counter()
            r = tracker.update(seq.frames[k])
            spent += time.perf_counter() - t0
            if p == 0:
                errors.append(np.abs(r.centre - seq.centres[k]).max() if r.ok else np.inf)
                iterations.append(r.iterations)
        per_pass.append(spent / (len(seq) - 1))
    return float(np.median(per_pass) * 1e6), np.array(errors), float(np.mean(iterations))


def _time_lk(seq, passes: int, crop_px: int | None):
    """OpenCV's LK for the window's centre; ``crop_px``: pass only the square of that side
    about the point (first image: once; each next image: about the guess, in the timing)."""
    win = (int(RECT[2]), int(RECT[3]))
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 0.01)
    p0 = np.array([[seq.centres[0]]], dtype=np.float32)
    prev, o_prev = seq.frames[0], np.zeros(2, np.float32)
    if crop_px:
        half = crop_px // 2
        o_prev = np.floor(seq.centres[0]).astype(np.float32) - half
        x, y = int(o_prev[0]), int(o_prev[1])
        prev = np.ascontiguousarray(prev[y : y + crop_px, x : x + crop_px])
    per_pass, errors = [], []
    for p in range(passes):
        guess = p0.copy()
        spent = 0.0
        for k in range(1, len(seq)):
            t0 = time.perf_counter()
            nxt, o_next = seq.frames[k], np.zeros(2, np.float32)
            if crop_px:
                o_next = np.floor(guess[0, 0]).astype(np.float32) - half
                x, y = int(o_next[0]), int(o_next[1])
                nxt = nxt[y : y + crop_px, x : x + crop_px]
            p1, status, _ = cv2.calcOpticalFlowPyrLK(
                prev, nxt, p0 - o_prev, guess - o_next, winSize=win, maxLevel=0,
                criteria=criteria, flags=cv2.OPTFLOW_USE_INITIAL_FLOW,
            )  # fmt: skip
            p1 = p1 + o_next
            spent += time.perf_counter() - t0
            ok = bool(status[0, 0])
            if ok:
                guess = p1
            if p == 0:
                errors.append(np.abs(p1[0, 0] - seq.centres[k]).max() if ok else np.inf)
        per_pass.append(spent / (len(seq) - 1))
    return float(np.median(per_pass) * 1e6), np.array(errors)


def run(quick: bool = False) -> dict:
    """The figures (see the module's docstring)."""
    frames, passes = (25, 5) if quick else (60, 15)
    seq = _images(frames)
    ours_us, ours_err, ours_it = _time_tracker(seq, SsdSettings(), passes)
    one_us, one_err, _ = _time_tracker(seq, SsdSettings(iterations=1), passes)
    affine_us, affine_err, affine_it = _time_tracker(seq, SsdSettings(model="affine"), passes)
    fa_us, fa_err, fa_it = _time_tracker(seq, SsdSettings(method="forward-additive"), passes)
    disc_us, disc_err, _ = _time_tracker(seq, SsdSettings(search="discrete"), max(2, passes // 3))
    lk_us, lk_err = _time_lk(seq, passes, None)
    lk_crop_us, lk_crop_err = _time_lk(seq, passes, LK_CROP_PX)
    return {
        "ssd_update_us_32": ours_us,
        "ssd_iterations": ours_it,
        "lk_opencv_us_32": lk_us,
        "ssd_over_lk": ours_us / lk_us,
        "lk_opencv_crop_us_32": lk_crop_us,
        "ssd_over_lk_crop": ours_us / lk_crop_us,
        "ssd_err_mean_px": float(ours_err.mean()),
        "ssd_err_max_px": float(ours_err.max()),
        "lk_err_mean_px": float(lk_err.mean()),
        "lk_err_max_px": float(lk_err.max()),
        "lk_crop_err_max_px": float(lk_crop_err.max()),
        "ssd_one_step_us_32": one_us,
        "ssd_one_step_err_max_px": float(one_err.max()),
        "ssd_forward_additive_us_32": fa_us,
        "ssd_forward_additive_iterations": fa_it,
        "ssd_forward_additive_err_max_px": float(fa_err.max()),
        "ssd_affine_us_32": affine_us,
        "ssd_affine_iterations": affine_it,
        "ssd_affine_err_max_px": float(affine_err.max()),
        "ssd_discrete_us_32_r8": disc_us,
        "ssd_discrete_err_max_px": float(disc_err.max()),
        "frames": frames - 1,
        "image": f"{SHAPE[1]}x{SHAPE[0]} uint8, noise 1 grey, {VELOCITY} px/frame",
    }


def print_table(figures: dict) -> None:
    """The figures as the bench prints them."""
    f = figures
    print(f"vservo ssd_window: one update of a 32x32 window, {f['frames']} frames of "
          f"{f['image']}")  # fmt: skip
    rows = (
        ("ssd (64), IC translation, to 0.01 px", "ssd_update_us_32", "ssd_err_mean_px",
         "ssd_err_max_px", f"{f['ssd_iterations']:.1f} it"),
        ("cv2.calcOpticalFlowPyrLK, level 0", "lk_opencv_us_32", "lk_err_mean_px",
         "lk_err_max_px", ""),
        (f"  same, on {LK_CROP_PX}x{LK_CROP_PX} crops", "lk_opencv_crop_us_32", None,
         "lk_crop_err_max_px", ""),
        ("ssd, one solve of (64) per image", "ssd_one_step_us_32", None,
         "ssd_one_step_err_max_px", "1 it"),
        ("ssd, forward-additive", "ssd_forward_additive_us_32", None,
         "ssd_forward_additive_err_max_px", f"{f['ssd_forward_additive_iterations']:.1f} it"),
        ("ssd, affine (IC)", "ssd_affine_us_32", None, "ssd_affine_err_max_px",
         f"{f['ssd_affine_iterations']:.1f} it"),
        ("ssd, discrete search +/-8 px", "ssd_discrete_us_32_r8", None,
         "ssd_discrete_err_max_px", "289 cand."),
    )  # fmt: skip
    print(f"  {'':<40}{'us':>9}{'mean px':>10}{'max px':>9}")
    for label, t, mean, worst, note in rows:
        m = f"{f[mean]:10.4f}" if mean else " " * 10
        print(f"  {label:<40}{f[t]:9.1f}{m}{f[worst]:9.4f}  {note}")
    print(f"  ours / OpenCV: {f['ssd_over_lk']:.2f} (on crops: {f['ssd_over_lk_crop']:.2f});"
          " goal: within 2x at equal or better accuracy")  # fmt: skip


if __name__ == "__main__":
    raise SystemExit(benchmarks.main(__spec__.name, __doc__, run, print_table))
