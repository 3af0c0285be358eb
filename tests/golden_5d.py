"""The 5d traces kept bit for bit across redesigns: three runs and the arrays compared.

``python -m tests.golden_5d`` writes ``tests/data/golden_5d.npz`` anew; do that only for a
change of the physics that the commit message names (a redesign must leave it unchanged).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

PATH = Path(__file__).parent / "data" / "golden_5d.npz"
ARRAYS = ("t", "T_cam_target", "velocity_cam", "features_px", "q")

# name -> parameter values of lesson 5d on top of its defaults
RUNS = {
    "default": {},
    "visp": "visp",  # ViSP's tutorial-ibvs-4pts start on the ideal device (see lesson 5d)
    "faults": {
        "delay_frames": 2,
        "noise_px": 0.5,
        "focal_error": 0.1,
        "principal_point_error_px": 8.0,
        "hand_eye_error_mm": 10.0,
        "hand_eye_error_deg": 2.0,
        "seed": 7,
        "max_steps": 300,
    },
}


def run_values(name: str) -> dict:
    """The parameter values of run ``name``."""
    spec = RUNS[name]
    if spec == "visp":
        from lessons.s5d_resolved_rate import visp_start

        return {"robot": "ideal", "start": visp_start(), "tolerance_px": 1e-3, "max_steps": 400}
    return dict(spec)


def make() -> dict[str, np.ndarray]:
    """The arrays of every run, as ``{run}/{array}``."""
    from app.course.lesson import get_lesson

    lesson = get_lesson("5d-resolved-rate")
    out = {}
    for name in RUNS:
        trace = lesson.run(run_values(name))
        for array in ARRAYS:
            out[f"{name}/{array}"] = np.asarray(getattr(trace, array))
    return out


if __name__ == "__main__":
    PATH.parent.mkdir(exist_ok=True)
    np.savez_compressed(PATH, **make())
    print(f"wrote {PATH}")
