"""The record of a run, the same type for every lesson: per-sample columns, metadata, metrics,
and ``.npz`` / ``.csv`` files read back by one :func:`load`.

A :class:`Trace` is ``t`` (N,) [s], named columns (each an array whose first axis is the
sample), the ``stop_reason``, ``meta`` (lesson id, parameter values, seed, ...) and a ``kind``
that names which :func:`metrics` apply. Sample ``i`` holds the state at ``t[i]`` *before* that
sample's command is applied. A servo loop's trace (kinds ``ibvs`` and ``pbvs``) has the
servo columns:

==========================  =====================================================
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

plus whatever columns its stages add (a PBVS run: ``T_world_ee``, ``T_hat_cam_target``,
``error_estimated``, ``error_true``, ``velocity_ee``). Other lessons record their own
columns (kind ``scene``). Columns read as attributes: ``trace.T_cam_target``.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from app.core import geometry as geo

__all__ = [
    "SERVO_COLUMNS",
    "Trace",
    "TraceRecorder",
    "chord_deviation",
    "load",
    "metrics",
    "pair_trace",
    "servo_columns",
]

SERVO_COLUMNS = (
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
_SCREW = ("Tx", "Ty", "Tz", "wx", "wy", "wz")
_RESERVED = ("t", "stop_reason", "meta_json", "kind", "columns_json")  # npz keys not columns


@dataclass(eq=False)
class Trace:
    """A run's record (see the module docstring); ``trace.NAME`` is column NAME."""

    t: np.ndarray
    columns: dict[str, np.ndarray] = field(default_factory=dict)
    stop_reason: str = ""
    meta: dict = field(default_factory=dict)
    kind: str = "scene"  # ibvs | pbvs | scene | pair: which metrics apply

    def __getattr__(self, name: str) -> np.ndarray:
        columns = self.__dict__.get("columns")
        if columns is None or name not in columns:
            raise AttributeError(f"this {self.__dict__.get('kind')} trace has no column {name!r}")
        return columns[name]

    def __len__(self) -> int:
        return len(self.t)

    def shapes(self) -> dict[str, list[int]]:
        """Each column's shape of one sample (``[]`` for a number)."""
        return {name: list(np.shape(a)[1:]) for name, a in self.columns.items()}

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
        out = {"t": self.t, **self.columns}
        out["stop_reason"] = np.array(self.stop_reason)
        out["meta_json"] = np.array(json.dumps(self.meta))
        out["kind"] = np.array(self.kind)
        out["columns_json"] = np.array(json.dumps(list(self.columns)))
        return out

    def to_csv(self) -> str:
        """The trace as CSV: ``# key: json`` header lines (stop reason, meta, kind, and each
        column's sample shape and type), then one row per sample."""
        buf = io.StringIO()
        buf.write(f"# stop_reason: {json.dumps(self.stop_reason)}\n")
        buf.write(f"# meta: {json.dumps(self.meta)}\n")
        buf.write(f"# kind: {json.dumps(self.kind)}\n")
        spec = {n: {"shape": s, "dtype": _dtype(self.columns[n])} for n, s in self.shapes().items()}
        buf.write(f"# columns: {json.dumps(spec)}\n")
        n = len(self)
        names, flat = ["t"], [np.asarray(self.t, dtype=float)]
        for name, shape in self.shapes().items():
            names += flat_names(name, shape)
            width = int(np.prod(shape))
            flat += list(np.asarray(self.columns[name], dtype=float).reshape(n, width).T)
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(names)
        for i in range(n):
            writer.writerow([repr(float(col[i])) for col in flat])
        return buf.getvalue()

    # --- metrics -----------------------------------------------------------------------
    def metrics(self, tolerance_px: float | None = None) -> dict:
        return metrics(self, tolerance_px)

    def part(self, label: str) -> Trace:
        """One run of a :func:`pair_trace` (its own length, kind and meta)."""
        parts = self.meta["parts"]
        if label not in parts:
            raise KeyError(f"this trace has no part {label!r}: {', '.join(parts)}")
        info = parts[label]
        n = info["samples"]
        prefix = f"{label}/"
        cols = {k[len(prefix) :]: v[:n] for k, v in self.columns.items() if k.startswith(prefix)}
        return Trace(self.t[:n], cols, info["stop_reason"], info["meta"], info["kind"])


def _dtype(array: np.ndarray) -> str:
    return "bool" if np.asarray(array).dtype == bool else "float"


def flat_names(name: str, shape: list[int]) -> list[str]:
    """The CSV columns of one column of sample shape ``shape``: ``name`` for a number; the
    pose entries ``name_ij`` of a (4,4); ``name_Tx`` ... ``name_wz`` of a ``velocity*``
    screw; ``name_p_u`` / ``name_p_v`` of ``features*`` (point p); else ``name_i``."""
    if not shape:
        return [name]
    if shape == [4, 4]:
        return [f"{name}_{i}{j}" for i in range(4) for j in range(4)]
    if shape == [6] and name.startswith("velocity"):
        return [f"{name}_{c}" for c in _SCREW]
    if len(shape) == 1 and name.startswith("features") and shape[0] % 2 == 0:
        return [f"{name}_{p}_{c}" for p in range(shape[0] // 2) for c in "uv"]
    return [f"{name}_{i}" for i in range(int(np.prod(shape)))]


def load(path: str | Path) -> Trace:
    """Read a trace written by :meth:`Trace.save` (``.npz`` or ``.csv``), of any lesson."""
    path = Path(path)
    if path.suffix == ".npz":
        with np.load(path, allow_pickle=False) as z:
            names = json.loads(str(z["columns_json"]))
            return Trace(
                t=z["t"],
                columns={name: z[name] for name in names},
                stop_reason=str(z["stop_reason"]),
                meta=json.loads(str(z["meta_json"])),
                kind=str(z["kind"]),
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
    col = {name: data[:, i] for i, name in enumerate(names)}  # other columns are ignored
    n = len(data)
    columns = {}
    for name, spec in dict(header.get("columns", {})).items():
        shape = list(spec["shape"])
        if not shape:
            array = col[name]
        else:
            names_ = flat_names(name, shape)
            flat = np.stack([col[c] for c in names_], axis=1) if names_ else np.empty((n, 0))
            array = flat.reshape(n, *shape)
        columns[name] = array.astype(bool) if spec["dtype"] == "bool" else array
    return Trace(
        t=col["t"],
        columns=columns,
        stop_reason=str(header.get("stop_reason", "")),
        meta=dict(header.get("meta", {})),
        kind=str(header.get("kind", "scene")),
    )


def pair_trace(labels: tuple[str, str], first: Trace, second: Trace) -> Trace:
    """Two runs stepped together as one trace (kind ``pair``): each column under
    ``label/name``, padded with NaN (False) to the longer run; ``meta["parts"]`` keeps each
    run's length, kind, stop reason and meta, so :meth:`Trace.part` gives it back."""
    longer = first if len(first) >= len(second) else second
    n = len(longer)
    columns: dict[str, np.ndarray] = {}
    parts = {}
    for label, trace in zip(labels, (first, second), strict=True):
        for name, array in trace.columns.items():
            fill = False if array.dtype == bool else np.nan
            pad = np.full((n - len(trace), *array.shape[1:]), fill, dtype=array.dtype)
            columns[f"{label}/{name}"] = np.concatenate([array, pad])
        parts[label] = {
            "samples": len(trace),
            "kind": trace.kind,
            "stop_reason": trace.stop_reason,
            "meta": trace.meta,
        }
    reason = "; ".join(f"{label}: {parts[label]['stop_reason']}" for label in labels)
    return Trace(longer.t.copy(), columns, reason, {"parts": parts}, "pair")


# --- metrics ---------------------------------------------------------------------------


def _straightness(path: np.ndarray) -> float:
    """Chord over arc length of a polyline (M, d): 1 for a straight path; 1 if it never moved."""
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    arc = float(steps.sum())
    if arc < 1e-12:
        return 1.0
    return float(np.linalg.norm(path[-1] - path[0]) / arc)


def chord_deviation(path: np.ndarray) -> float:
    """The largest distance [m] of a polyline's points (M,3) from its chord (first to last).

    0 for a straight path. If the path ends where it began, the distance from that point.
    """
    path = np.asarray(path, dtype=float).reshape(-1, 3)
    if len(path) < 2:
        return 0.0
    d = path - path[0]
    chord = path[-1] - path[0]
    length = float(np.linalg.norm(chord))
    if length < 1e-12:
        return float(np.linalg.norm(d, axis=1).max())
    along = d @ (chord / length)
    return float(np.linalg.norm(d - np.outer(along, chord / length), axis=1).max())


def metrics(trace: Trace, tolerance_px: float | None = None) -> dict:
    """What a run achieved, by its kind: :func:`image_metrics` (``ibvs``),
    :func:`pose_metrics` (``pbvs``), :func:`app.sim.architectures.architecture_metrics`
    (``architecture``), each part's prefixed by its label (``pair``), or the last sample's
    columns (``scene``)."""
    if trace.kind == "ibvs":
        return image_metrics(trace, tolerance_px)
    if trace.kind == "pbvs":
        return pose_metrics(trace)
    if trace.kind == "architecture":  # the joint-dynamics loop's own (a sibling module)
        from app.sim.architectures import architecture_metrics

        return architecture_metrics(trace)
    if trace.kind == "pair":
        out: dict = {}
        for label in trace.meta["parts"]:
            part = trace.part(label)
            out.update({f"{label} {key}": value for key, value in part.metrics().items()})
        return out
    out = {"samples": len(trace), "stop_reason": trace.stop_reason}
    if len(trace):
        out["time_s"] = float(trace.t[-1])
        for name, array in trace.columns.items():
            if np.ndim(array) == 1:
                out[name] = array[-1].item()
    return out


def image_metrics(trace: Trace, tolerance_px: float | None = None) -> dict:
    """What an image-based run achieved.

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


def pose_metrics(trace: Trace) -> dict:
    """What a pose-based run achieved.

    ``converged``: the estimated error fell below the tolerances in ``meta``;
    ``final_position_error_mm`` / ``final_rotation_error_deg``: the *true* end-effector
    against e* at the last sample; ``final_estimated_*``: what the controller saw;
    ``ee_path_deviation_mm``: the largest distance of the end-effector's origin from the
    straight line between its first and last positions; ``image_straightness`` (chord /
    length of the worst image path) from :func:`image_metrics`.
    """
    tol_mm = float(trace.meta.get("tolerance_mm", 0.5))
    tol_deg = float(trace.meta.get("tolerance_deg", 0.05))
    n = len(trace)
    est = trace.error_estimated.reshape(n, 6)
    true = trace.error_true.reshape(n, 6)
    est_mm = 1e3 * np.linalg.norm(est[:, :3], axis=1)
    est_deg = np.degrees(np.linalg.norm(est[:, 3:], axis=1))
    below = np.flatnonzero((est_mm < tol_mm) & (est_deg < tol_deg))
    out: dict = {
        "converged": bool(below.size),
        "samples_to_converge": int(below[0]) if below.size else None,
        "steps": n,
        "time_s": float(trace.t[-1]) if n else 0.0,
        "stop_reason": trace.stop_reason,
    }
    if n:
        out["final_position_error_mm"] = 1e3 * float(np.linalg.norm(true[-1, :3]))
        out["final_rotation_error_deg"] = float(np.degrees(np.linalg.norm(true[-1, 3:])))
        out["final_estimated_position_error_mm"] = float(est_mm[-1])
        out["final_estimated_rotation_error_deg"] = float(est_deg[-1])
        out["ee_path_deviation_mm"] = 1e3 * chord_deviation(trace.T_world_ee[:, :3, 3])
    base = image_metrics(trace)
    for key in ("image_straightness", "final_image_error_px", "max_depth_m"):
        if key in base:
            out[key] = base[key]
    out["joint_limits_hit"] = bool(np.any(trace.limited))
    return out


def servo_columns(n_points: int, n_joints: int, **extra: tuple[int, ...]) -> dict:
    """The servo columns' sample shapes for ``n_points`` points and ``n_joints`` joints, then
    ``extra`` (name -> sample shape)."""
    return {
        "T_cam_target": (4, 4),
        "velocity_cam": (6,),
        "features_px": (2 * n_points,),
        "features_desired_px": (2 * n_points,),
        "error_norm": (),
        "depth": (n_points,),
        "condition": (),
        "limited": (),
        "q": (n_joints,),
        **extra,
    }


class TraceRecorder:
    """Collects samples while a loop runs; :meth:`finish` makes the :class:`Trace`.

    ``widths``: each column's sample shape, so that an empty trace still has honest shapes
    (``()`` for a number). Columns are recorded in that order; :meth:`append` takes one
    value per column.
    """

    def __init__(self, meta: dict, widths: Mapping[str, tuple[int, ...]], kind: str = "scene"):
        self.meta = meta
        self.kind = kind
        self.shapes = {name: tuple(shape) for name, shape in widths.items()}
        self.rows: dict[str, list] = {name: [] for name in ("t", *self.shapes)}

    def __len__(self) -> int:
        return len(self.rows["t"])

    def append(self, **sample) -> None:
        for name in self.rows:
            self.rows[name].append(sample[name])

    def latest(self, name: str, count: int | None = None) -> np.ndarray:
        """The last ``count`` values of one column (all when None), as an array."""
        values = self.rows[name] if count is None else self.rows[name][-count:]
        return np.asarray(values)

    def clear(self) -> None:
        for values in self.rows.values():
            values.clear()

    def finish(self, stop_reason: str) -> Trace:
        n = len(self)
        columns = {}
        for name, shape in self.shapes.items():
            dtype = bool if name == "limited" else float
            values = self.rows[name]
            columns[name] = np.asarray(values, dtype=dtype).reshape(n, *shape)
        t = np.asarray(self.rows["t"], dtype=float)
        return Trace(t, columns, stop_reason, self.meta, self.kind)
