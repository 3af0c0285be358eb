"""The record of a run: per-sample arrays, metadata, metrics, and ``.npz`` / ``.csv`` files.

Sample ``i`` holds the state at ``t[i]`` *before* that sample's command is applied:

==========================  =====================================================
``t`` (N,)                  time [s]
``T_cam_target`` (N,4,4)    the true pose of the target in the camera frame
``velocity_cam`` (N,6)      the commanded camera screw ``[T; Omega]`` [m/s, rad/s]
``features_px`` (N,2k)      the measured features [px] (with noise)
``features_desired_px``     the desired features [px] (N,2k)
``error_norm`` (N,)         ``||f_d - f||`` over all coordinates [px]
``depth`` (N,k)             the true depths of the points [m]
``condition`` (N,)          condition number of the Jacobian the law inverted
``limited`` (N,)            the device hit a joint velocity or position limit
``q`` (N,nq)                joint positions [rad] (nq = 0 for the ideal device)
==========================  =====================================================

plus ``stop_reason`` and ``meta`` (lesson id, parameter values, seed, true and estimated
intrinsics, goal pose, vservo version).
"""

from __future__ import annotations

import csv
import io
import json
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from app.core import geometry as geo

__all__ = ["Trace", "TraceRecorder", "load", "metrics"]

ARRAYS = (
    "t",
    "T_cam_target",
    "velocity_cam",
    "features_px",
    "features_desired_px",
    "error_norm",
    "depth",
    "condition",
    "limited",
    "q",
)


@dataclass
class Trace:
    """A finished run (see the module docstring for the fields)."""

    t: np.ndarray
    T_cam_target: np.ndarray
    velocity_cam: np.ndarray
    features_px: np.ndarray
    features_desired_px: np.ndarray
    error_norm: np.ndarray
    depth: np.ndarray
    condition: np.ndarray
    limited: np.ndarray
    q: np.ndarray
    stop_reason: str = ""
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.t)

    # --- files -------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write ``.npz`` or ``.csv`` (chosen by the suffix); returns the path."""
        path = Path(path)
        if path.suffix == ".npz":
            with open(path, "wb") as fh:
                np.savez_compressed(fh, **self._npz_dict())
        elif path.suffix == ".csv":
            path.write_text(self.to_csv())
        else:
            raise ValueError(f"a trace is saved as .npz or .csv, not {path.suffix or path.name!r}")
        return path

    def _npz_dict(self) -> dict:
        out = {name: getattr(self, name) for name in ARRAYS}
        out["stop_reason"] = np.array(self.stop_reason)
        out["meta_json"] = np.array(json.dumps(self.meta))
        return out

    def _columns(self) -> list[tuple[str, np.ndarray]]:
        n = len(self)
        cols: list[tuple[str, np.ndarray]] = [("t", self.t)]
        T = self.T_cam_target.reshape(n, 16)
        cols += [(f"T_cam_target_{i}{j}", T[:, 4 * i + j]) for i in range(4) for j in range(4)]
        cols += [(f"velocity_cam_{c}", self.velocity_cam[:, i]) for i, c in enumerate(_SCREW)]
        k = self.features_px.shape[1] // 2
        for name in ("features_px", "features_desired_px"):
            arr = getattr(self, name)
            for p in range(k):
                cols += [(f"{name}_{p}_u", arr[:, 2 * p]), (f"{name}_{p}_v", arr[:, 2 * p + 1])]
        cols.append(("error_norm", self.error_norm))
        cols += [(f"depth_{p}", self.depth[:, p]) for p in range(self.depth.shape[1])]
        cols.append(("condition", self.condition))
        cols.append(("limited", self.limited.astype(int)))
        cols += [(f"q_{j}", self.q[:, j]) for j in range(self.q.shape[1])]
        return cols

    def to_csv(self) -> str:
        """The trace as CSV: ``# key: json`` header lines, then one row per sample."""
        buf = io.StringIO()
        buf.write(f"# stop_reason: {json.dumps(self.stop_reason)}\n")
        buf.write(f"# meta: {json.dumps(self.meta)}\n")
        cols = self._columns()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow([name for name, _ in cols])
        for i in range(len(self)):
            writer.writerow([repr(float(col[i])) for _, col in cols])
        return buf.getvalue()

    # --- metrics -----------------------------------------------------------------------
    def metrics(self, tolerance_px: float | None = None) -> dict:
        return metrics(self, tolerance_px)


_SCREW = ("Tx", "Ty", "Tz", "wx", "wy", "wz")


def load(path: str | Path) -> Trace:
    """Read a trace written by :meth:`Trace.save` (``.npz`` or ``.csv``)."""
    path = Path(path)
    if path.suffix == ".npz":
        with np.load(path, allow_pickle=False) as z:
            arrays = {name: z[name] for name in ARRAYS}
            return Trace(
                **arrays, stop_reason=str(z["stop_reason"]), meta=json.loads(str(z["meta_json"]))
            )
    if path.suffix == ".csv":
        return _from_csv(path.read_text())
    raise ValueError(f"a trace is read from .npz or .csv, not {path.suffix or path.name!r}")


def _from_csv(text: str) -> Trace:
    lines = text.splitlines()
    header: dict[str, object] = {}
    while lines and lines[0].startswith("# "):
        key, _, value = lines.pop(0)[2:].partition(": ")
        header[key] = json.loads(value)
    rows = list(csv.reader(lines))
    names = rows[0]
    data = np.array(rows[1:], dtype=float).reshape(-1, len(names))
    col = {name: data[:, i] for i, name in enumerate(names)}

    def group(prefix: str, suffix: str = r"\d+") -> np.ndarray:
        """The columns named exactly ``prefix`` + ``suffix`` (a regex), in file order."""
        pattern = re.compile(re.escape(prefix) + suffix)
        picked = [name for name in names if pattern.fullmatch(name)]
        return (
            np.stack([col[name] for name in picked], axis=1) if picked else np.empty((len(data), 0))
        )

    n = len(data)
    return Trace(
        t=col["t"],
        T_cam_target=group("T_cam_target_", r"\d\d").reshape(n, 4, 4),
        velocity_cam=group("velocity_cam_", "(?:" + "|".join(_SCREW) + ")"),
        features_px=group("features_px_", r"\d+_[uv]"),
        features_desired_px=group("features_desired_px_", r"\d+_[uv]"),
        error_norm=col["error_norm"],
        depth=group("depth_"),
        condition=col["condition"],
        limited=col["limited"].astype(bool),
        q=group("q_"),
        stop_reason=str(header.get("stop_reason", "")),
        meta=dict(header.get("meta", {})),
    )


def _straightness(path: np.ndarray) -> float:
    """Chord over arc length of a polyline (M, d): 1 for a straight path; 1 if it never moved."""
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    arc = float(steps.sum())
    if arc < 1e-12:
        return 1.0
    return float(np.linalg.norm(path[-1] - path[0]) / arc)


def metrics(trace: Trace, tolerance_px: float | None = None) -> dict:
    """What a run achieved.

    ``converged``: the error fell below ``tolerance_px`` (default: the run's own tolerance in
    ``meta``); ``samples_to_converge``: the index of the first such sample (None if never);
    final image error [px]; final pose error against the goal pose in ``meta`` [mm, deg];
    the largest point depth [m]; straightness (chord / path length, 1 = straight) of the
    worst image-point path and of the camera's 3D path relative to the target.
    """
    tol = float(trace.meta.get("tolerance_px", 0.5) if tolerance_px is None else tolerance_px)
    below = np.flatnonzero(trace.error_norm < tol)
    out: dict = {
        "converged": bool(below.size),
        "samples_to_converge": int(below[0]) if below.size else None,
        "steps": len(trace),
        "time_s": float(trace.t[-1]) if len(trace) else 0.0,
        "stop_reason": trace.stop_reason,
        "final_image_error_px": float(trace.error_norm[-1]) if len(trace) else float("nan"),
    }
    goal = trace.meta.get("goal_T_cam_target")
    if goal is not None and len(trace):
        # The final camera pose in the goal camera's frame: identity when the task is done.
        T_goalcam_cam = np.asarray(goal) @ geo.inverse(trace.T_cam_target[-1])
        out["final_position_error_mm"] = 1e3 * float(np.linalg.norm(T_goalcam_cam[:3, 3]))
        out["final_rotation_error_deg"] = float(
            np.degrees(geo.rotation_angle(T_goalcam_cam[:3, :3]))
        )
    out["max_depth_m"] = float(np.nanmax(trace.depth)) if trace.depth.size else float("nan")
    k = trace.features_px.shape[1] // 2
    if len(trace) > 1 and k:
        paths = trace.features_px.reshape(len(trace), k, 2)
        out["image_straightness"] = min(_straightness(paths[:, p]) for p in range(k))
        cam_in_target = np.array([geo.inverse(T)[:3, 3] for T in trace.T_cam_target])
        out["path_3d_straightness"] = _straightness(cam_in_target)
    out["joint_limits_hit"] = bool(np.any(trace.limited))
    return out


class TraceRecorder:
    """Collects samples while a loop runs; :meth:`finish` makes the :class:`Trace`."""

    def __init__(self, meta: dict, n_points: int = 0, n_joints: int = 0):
        self.meta = meta
        self.rows: dict[str, list] = {name: [] for name in ARRAYS}
        # Shapes of one sample's fields, so that an empty trace still has honest shapes.
        self._widths = {
            "velocity_cam": 6,
            "features_px": 2 * n_points,
            "features_desired_px": 2 * n_points,
            "depth": n_points,
            "q": n_joints,
        }

    def __len__(self) -> int:
        return len(self.rows["t"])

    def append(self, **sample) -> None:
        for name in ARRAYS:
            self.rows[name].append(sample[name])

    def latest(self, name: str, count: int | None = None) -> np.ndarray:
        """The last ``count`` values of one field (all when None), as an array."""
        values = self.rows[name] if count is None else self.rows[name][-count:]
        return np.asarray(values)

    def finish(self, stop_reason: str) -> Trace:
        arrays = {}
        for name in ARRAYS:
            values = self.rows[name]
            arrays[name] = np.asarray(values, dtype=float if name != "limited" else bool)
        if len(self) == 0:  # a run stopped before its first sample: keep the shapes honest
            arrays["T_cam_target"] = np.empty((0, 4, 4))
            for name, width in self._widths.items():
                arrays[name] = np.empty((0, width))
        return Trace(**arrays, stop_reason=stop_reason, meta=self.meta)
