"""Many ideal-device IBVS runs advanced together, one vectorised numpy pass per sample
(tutorial VII: stability maps over gain, delay, calibration error and start pose).

:class:`BatchIbvs` holds ``B`` runs of the eye-in-hand point-feature loop of
:class:`~app.sim.servo_loop.ServoLoop` on the :class:`~app.robot.devices.IdealDevice`
(lesson 5d with ``robot = ideal``) and advances every run that is still going by one sample
per :meth:`BatchIbvs.step`. Each pass does, for all those runs at once, what one
:meth:`~app.sim.pipeline.Pipeline.step` does for one:

1. sense: ``T_cam_target = (T_world_ee T_ee_cam)^-1 T_world_target``, the points in the
   camera, perspective projection (16) and pixels with the true intrinsics; the view faults
   of :func:`app.core.fault.view_fault` (behind, outside, runaway), worded as
   :class:`~app.sim.stages.sense.EyeInHandPoints` words them;
2. extract: true pixels + ``noise_px`` times the run's own standard normals (see *noise*);
3. law: pixels to image plane with the *estimated* intrinsics, the stacked camera-motion
   Jacobian (48) at the current features, at the goal or the mean of the two, with the true,
   goal or a fixed depth, and ``u = K J+ e`` (55) through the eigendecomposition of the Gram
   matrix, as :func:`app.control.ibvs.pseudo_inverse_solve` does (eqs 50 and 52), with its
   singular and non-finite faults; then :func:`app.core.fault.command_fault`;
4. record the sample; stop on ``converged`` (``||f_d - f|| < tolerance``, raised to 3 sigma
   of the noise floor as :meth:`~app.sim.pipeline.LoopSettings.effective_tolerance` does);
5. act: a batched latency line (whole samples and a fraction, as
   :class:`~app.sim.latency.LatencyLine`) and the ideal device's exact SE(3) exponential of
   each held piece, ``T_world_ee <- T_world_ee T_ee_f exp(v dt) T_f_ee``, with the estimated
   hand-eye pose ``T_ee_f``; the exponential is pinocchio's ``exp6`` closed form, written out
   for a stack of screws (:func:`exp6_batch`).

A run that stops keeps its place in every array: it is masked out of the later passes, never
removed, and its ``stop_reason`` (the single loop's sentence) and ``samples`` (the sample at
which it stopped: the single loop's ``k``) stay. Runs agree with the single loop, on this
machine to the last bit (tests/test_batch.py: 50 random runs against
:class:`~app.sim.servo_loop.ServoLoop`, per step, to 1e-12 in ``T_cam_target``,
``velocity_cam``, ``features_px`` and ``error_norm``, same stop sample and reason).

*Noise.* The single loop draws ``rng.normal(0, noise_px, (n, 2))`` per sample from
``np.random.default_rng(seed)``; numpy computes that as ``0 + noise_px * z`` with ``z`` the
generator's next standard normals. Each run here owns one generator of its seed and draws
its standard normals ahead, :data:`NOISE_CHUNK` samples at a time, in the same order (one
block ``(n, 2)`` per sample taken): the same numbers to the last bit. A run with
``noise_px = 0`` draws nothing, as the single loop.

*Solvers.* ``solver="eigh"`` (default) mirrors the single loop's pseudo-inverse and records
``cond(J)``; ``solver="solve"`` takes ``J+ e = G^-1 J^T e`` with ``G^-1`` from one batched
inverse, and rules on singularity by the bound ``cond(G) <= tr(G) tr(G^-1)`` (falling back to
the eigenvalues only for the runs the bound cannot clear): about twice as fast at N = 1000,
the same stops on the tests' runs, but numbers equal only to the rounding of the normal
equations (``eps cond(G)``: up to 2e-9 px and 7e-11 m/s on those runs, not 1e-12), and the
``condition`` column NaN. Use it for maps, not for traces compared with the single loop.
A Jacobian at the goal (``jacobian = desired``) is constant: its decomposition is made once
per run.

PBVS is not batched here: the pose loop estimates the target pose with OpenCV's
``solvePnP`` (IPPE, or Levenberg-Marquardt from the last estimate), which a numpy pass cannot
reproduce to 1e-12.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from app.control.ibvs import DEPTH_CHOICES, JACOBIAN_CHOICES, SINGULAR_CONDITION
from app.core.camera import MIN_DEPTH_M, Intrinsics
from app.core.fault import RUNAWAY_DEPTH_M, RUNAWAY_SPEED
from app.robot.devices import T_EE_CAM_DEFAULT, panda_home_T_world_ee
from app.sim.trace import Trace, servo_columns

__all__ = [
    "BatchIbvs",
    "NOISE_CHUNK",
    "RECORDED",
    "STOP_KINDS",
    "exp6_batch",
    "inverse_batch",
]

NOISE_CHUNK = 128  # samples of standard normals each noisy run draws ahead
RECORDED = ("T_cam_target", "velocity_cam", "features_px", "error_norm", "depth", "condition")
# What ``stop_kind`` codes mean (index = code); "running" until the run stops.
STOP_KINDS = (
    "running",
    "converged",
    "max_steps",
    "behind",  # a point behind the camera
    "outside",  # a feature left the image
    "runaway",  # the target is more than RUNAWAY_DEPTH_M away
    "jacobian_not_finite",
    "singular",  # cond(J) above SINGULAR_CONDITION
    "command_not_finite",
    "command_runaway",  # a commanded speed above RUNAWAY_SPEED
)
_CODE = {name: i for i, name in enumerate(STOP_KINDS)}
_EPS = float(np.finfo(float).eps)
_TAYLOR = _EPS**0.25  # pinocchio's TaylorSeriesExpansion<double>::precision<3>()


def inverse_batch(T: np.ndarray) -> np.ndarray:
    """``T_b_a`` of each pose ``T_a_b`` (..., 4, 4): ``[R^T, -R^T t]`` (as geometry.inverse)."""
    out = np.zeros(T.shape)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -(Rt @ T[..., :3, 3:4])[..., 0]
    out[..., 3, 3] = 1.0
    return out


def exp6_batch(xi: np.ndarray) -> np.ndarray:
    """The SE(3) exponential (..., 4, 4) of twists ``xi = [v; w]`` (..., 6) held for 1 s.

    Pinocchio's ``exp6`` closed form (explog.hxx), term by term: with ``t^2 = |w|^2 + eps^2``,
    ``R = cos t I + (sin t / t) sk(w) + ((1 - cos t) / t^2) w w^T`` (Rodrigues) and
    ``p = (sin t / t) v + ((1 - sin t / t) / t^2) (w . v) w + ((1 - cos t) / t^2) w x v``,
    with the same second-order Taylor forms below ``t = eps^(1/4)``.
    """
    xi = np.asarray(xi, dtype=float)
    v = xi[..., :3]
    w = xi[..., 3:]
    w0, w1, w2 = w[..., 0], w[..., 1], w[..., 2]
    t2 = (w0 * w0 + w1 * w1 + w2 * w2) + _EPS * _EPS
    t = np.sqrt(t2)
    st, ct = np.sin(t), np.cos(t)
    inv_t2 = 1.0 / t2
    small = t < _TAYLOR
    a_wxv = (1.0 - ct) * inv_t2
    a_v = st / t
    a_w = (1.0 - a_v) * inv_t2
    diag = ct
    if small.any():
        a_wxv = np.where(small, 0.5 - t2 / 24, a_wxv)
        a_v = np.where(small, 1.0 - t2 / 6, a_v)
        a_w = np.where(small, 1.0 / 6 - t2 / 120, a_w)
        diag = np.where(small, 1.0 - t2 / 2, ct)
    out = np.zeros(xi.shape[:-1] + (4, 4))
    v0, v1, v2 = v[..., 0], v[..., 1], v[..., 2]
    wv = w0 * v0 + w1 * v1 + w2 * v2
    cross = np.stack([w1 * v2 - w2 * v1, w2 * v0 - w0 * v2, w0 * v1 - w1 * v0], axis=-1)
    out[..., :3, 3] = a_v[..., None] * v + (a_w * wv)[..., None] * w + a_wxv[..., None] * cross
    R = out[..., :3, :3]
    R[...] = (a_wxv[..., None] * w)[..., :, None] * w[..., None, :]
    R[..., 0, 1] -= a_v * w2
    R[..., 1, 0] += a_v * w2
    R[..., 0, 2] += a_v * w1
    R[..., 2, 0] -= a_v * w1
    R[..., 1, 2] -= a_v * w0
    R[..., 2, 1] += a_v * w0
    for i in range(3):
        R[..., i, i] += diag
    out[..., 3, 3] = 1.0
    return out


def _camera_jacobian(uv: np.ndarray, depth: np.ndarray, focal_m: np.ndarray) -> np.ndarray:
    """The stacked camera-motion Jacobian (48) (B, 2n, 6) of points ``uv`` (B, n, 2) [m] at
    ``depth`` (B, n) [m], focal ``focal_m`` (B,) [m]: eq (47) negated (a camera moving with
    screw v sees static points move with -v), written as
    :class:`~app.core.features.StackedJacobian` evaluates it."""
    B, n = depth.shape
    lam = focal_m[:, None]
    inv_lam = 1.0 / lam
    inv_z = 1.0 / depth
    u, v = uv[..., 0], uv[..., 1]
    uv_l = (u * v) * inv_lam
    J = np.empty((B, n, 2, 6))
    J[..., 0, 0] = -(lam * inv_z)
    J[..., 0, 1] = 0.0
    J[..., 0, 2] = u * inv_z
    J[..., 0, 3] = uv_l
    J[..., 0, 4] = -((u * u) * inv_lam + lam)
    J[..., 0, 5] = v
    J[..., 1, 0] = 0.0
    J[..., 1, 1] = J[..., 0, 0]
    J[..., 1, 2] = v * inv_z
    J[..., 1, 3] = (v * v) * inv_lam + lam
    J[..., 1, 4] = -uv_l
    J[..., 1, 5] = -u
    return J.reshape(B, 2 * n, 6)


def _per_run(value, count: int, name: str, dtype=float) -> np.ndarray:
    out = np.asarray(value, dtype=dtype)
    if out.ndim == 0:
        return np.full(count, out, dtype=dtype)
    if out.shape != (count,):
        raise ValueError(f"{name}: one value or one per run ({count}), got shape {out.shape}")
    return out.copy()


def _poses(value, count: int, name: str) -> np.ndarray:
    T = np.asarray(value, dtype=float)
    if T.shape == (4, 4):
        return np.broadcast_to(T, (count, 4, 4)).copy()
    if T.shape != (count, 4, 4):
        raise ValueError(f"{name}: one pose (4,4) or one per run ({count},4,4), got {T.shape}")
    return T.copy()


def _choices(value, count: int, name: str, choices: tuple[str, ...]) -> np.ndarray:
    values = [value] * count if isinstance(value, str) else list(value)
    if len(values) != count:
        raise ValueError(f"{name}: one value or one per run ({count}), got {len(values)}")
    bad = [v for v in values if v not in choices]
    if bad:
        raise ValueError(f"{name} must be one of {choices}, got {bad[0]!r}")
    return np.array([choices.index(v) for v in values], dtype=np.int8)


def _intrinsics(value, count: int, name: str) -> list[Intrinsics]:
    if isinstance(value, Intrinsics):
        return [value] * count
    values = list(value)
    if len(values) != count or not all(isinstance(v, Intrinsics) for v in values):
        raise ValueError(f"{name}: one Intrinsics or one per run ({count})")
    return values


class BatchIbvs:
    """``B`` ideal-device IBVS runs of lesson 5d's loop, advanced together (module docstring).

    Per run (one value for all, or a sequence of ``B``):

    * ``start`` (B,4,4): the target's pose in the camera at the start (``T_cam_target``);
      ``goal`` (4,4) or (B,4,4): where the desired image is taught (it must be in view);
    * ``points_target`` (n,3) [m]: the target's points (shared);
    * ``gain`` K [1/s], ``period`` T [s], ``delay_frames`` [samples] (whole and fractional),
      ``noise_px`` [px] and ``seed`` (the noise generator's);
    * ``jacobian`` (current | desired | mean), ``depth`` (true | goal | fixed) and
      ``depth_value`` [m], as :class:`~app.control.ibvs.IbvsSettings`;
    * ``intrinsics``: the true camera; ``intrinsics_estimated``: what the controller believes
      (calibration errors, e.g. ``Intrinsics().with_errors(...)``), as ResolvedRateIbvs takes it;
    * ``T_ee_cam``: the true camera mount; ``T_ee_cam_estimated``: the believed one, in which
      the device resolves the screw (hand-eye error); ``T_world_ee``: where the hand starts
      (default: the Panda's home, as 5d's ideal device);
    * ``tolerance_px`` [px], ``max_steps`` [samples], ``stop_on_convergence``.

    ``record``: True for every column of :data:`RECORDED`, or the names wanted (an empty
    tuple for a map: only the per-run summaries). ``solver``: "eigh" | "solve".

    State after a pass: ``samples`` (B,) samples taken (the single loop's ``k``),
    ``stop_reason`` (list, None while running), ``stop_kind`` (B,) codes of
    :data:`STOP_KINDS`, ``active`` (B,) bool; per-run summaries ``error_norm_first``,
    ``error_norm_last``, ``error_norm_max`` [px] (NaN before any sample), ``converged`` (B,)
    and :meth:`T_cam_target` (B,4,4) now; :meth:`column` (S,B,...) and :meth:`trace` for the
    recorded columns (every sample of every run is kept: pass ``record=()`` for large maps).
    """

    def __init__(
        self,
        start,
        goal,
        points_target,
        *,
        gain=0.5,
        period=0.04,
        delay_frames=0.0,
        noise_px=0.0,
        seed=0,
        jacobian="current",
        depth="true",
        depth_value=1.0,
        intrinsics: Intrinsics | None = None,
        intrinsics_estimated=None,
        T_ee_cam=None,
        T_ee_cam_estimated=None,
        T_world_ee=None,
        tolerance_px=0.5,
        max_steps=1000,
        stop_on_convergence: bool = True,
        record: bool | Sequence[str] = True,
        solver: str = "eigh",
    ):
        start = np.asarray(start, dtype=float)
        if start.ndim == 2:
            start = start[None]
        if start.ndim != 3 or start.shape[1:] != (4, 4):
            raise ValueError(f"start: poses (B,4,4), got shape {start.shape}")
        B = self.count = start.shape[0]
        P = np.asarray(points_target, dtype=float).reshape(-1, 3)
        n = self.n_points = P.shape[0]
        if n == 0:
            raise ValueError("points_target: at least one point")
        if solver not in ("eigh", "solve"):
            raise ValueError(f"solver must be 'eigh' or 'solve', got {solver!r}")
        self.solver = solver
        self.points_target = P
        self.gain = _per_run(gain, B, "gain")
        self.period = _per_run(period, B, "period")
        self.delay_frames = _per_run(delay_frames, B, "delay_frames")
        if not (self.delay_frames >= 0).all():
            raise ValueError("delay_frames must be >= 0 samples")
        self.noise_px = _per_run(noise_px, B, "noise_px")
        self.seed = _per_run(seed, B, "seed", dtype=np.int64)
        self.jacobian = _choices(jacobian, B, "jacobian", JACOBIAN_CHOICES)
        self.depth_mode = _choices(depth, B, "depth", DEPTH_CHOICES)
        self.depth_value = _per_run(depth_value, B, "depth_value")
        self.max_steps = _per_run(max_steps, B, "max_steps", dtype=np.int64)
        self.stop_on_convergence = bool(stop_on_convergence)
        self.tolerance_px = np.maximum(
            _per_run(tolerance_px, B, "tolerance_px"),
            3.0 * self.noise_px * math.sqrt(2 * n),
        )  # LoopSettings.effective_tolerance(2n)

        # The true world: the hand, the true mount, the target placed at start from the camera.
        true = intrinsics or Intrinsics()
        self.intrinsics = true
        self.T_ee_cam = _poses(T_EE_CAM_DEFAULT if T_ee_cam is None else T_ee_cam, B, "T_ee_cam")
        T0 = panda_home_T_world_ee() if T_world_ee is None else T_world_ee
        self.T_world_ee = _poses(T0, B, "T_world_ee")
        self.T_world_target = (self.T_world_ee @ self.T_ee_cam) @ start
        self._px_per_m = 1.0 / np.asarray(true.pixel_size_m, dtype=float)
        self._centre = np.asarray(true.principal_point_px, dtype=float)
        self._size = np.asarray(true.resolution_px, dtype=float)
        self._focal = float(true.focal_m)

        # The teach-by-showing goal image, with the true camera (as 5d's build).
        goal = _poses(goal, B, "goal")
        Pg = P @ np.swapaxes(goal[:, :3, :3], 1, 2) + goal[:, None, :3, 3]
        px_g, _, behind_g, outside_g = self._project(Pg)
        if (behind_g | outside_g).any():
            bad = int(np.flatnonzero((behind_g | outside_g).any(axis=1))[0])
            raise ValueError(f"goal of run {bad}: the target is not fully in view there")
        self.goal = goal
        self.desired_px = px_g  # (B, n, 2)
        self.goal_depth = Pg[..., 2].copy()

        # What the controller believes: intrinsics, hand-eye pose.
        est = _intrinsics(
            true if intrinsics_estimated is None else intrinsics_estimated,
            B,
            "intrinsics_estimated",
        )
        self.intrinsics_estimated = est
        self._focal_est = np.array([e.focal_m for e in est])
        self._centre_est = np.array([e.principal_point_px for e in est], dtype=float)
        self._m_per_px_est = np.array([e.pixel_size_m for e in est], dtype=float)
        desired_uv = (self.desired_px - self._centre_est[:, None]) * self._m_per_px_est[:, None]
        self._f_desired = desired_uv.reshape(B, 2 * n)
        T_f = _poses(
            self.T_ee_cam if T_ee_cam_estimated is None else T_ee_cam_estimated,
            B,
            "T_ee_cam_estimated",
        )
        self.T_ee_cam_estimated = T_f
        self._T_f_inv = inverse_batch(T_f)

        # J at the goal (desired and mean): constant per run; its decomposition too.
        fixed = self.depth_mode == DEPTH_CHOICES.index("fixed")
        goal_z = np.where(fixed[:, None], self.depth_value[:, None], self.goal_depth)
        self._J_goal = _camera_jacobian(desired_uv, goal_z, self._focal_est)
        self._tall = 2 * n >= 6
        self._desired = self.jacobian == JACOBIAN_CHOICES.index("desired")
        self._goal_solution = None
        if self._desired.any():
            self._goal_solution = self._decompose(self._J_goal, force_eigh=True)

        # The latency line: a ring of the last commands per run.
        self._whole = np.floor(self.delay_frames).astype(np.int64)
        self._fraction = self.delay_frames - self._whole
        self._ring = int(self._whole.max()) + 2
        self._history = np.zeros((B, self._ring, 6))
        self._pushes = 0

        # Noise: one generator per noisy run, drawn ahead in chunks.
        self._noisy = np.flatnonzero(self.noise_px > 0)
        self._rngs = {int(b): np.random.default_rng(int(self.seed[b])) for b in self._noisy}
        self._noise = np.zeros((B, NOISE_CHUNK, n, 2)) if self._noisy.size else None

        # Run state.
        self.pass_index = 0  # passes made (= the sample index of the next pass)
        self.samples = np.zeros(B, dtype=np.int64)
        self.active = np.ones(B, dtype=bool)
        self.stop_reason: list[str | None] = [None] * B
        self.stop_kind = np.zeros(B, dtype=np.int8)
        self.error_norm_first = np.full(B, np.nan)
        self.error_norm_last = np.full(B, np.nan)
        self.error_norm_max = np.full(B, np.nan)
        if record is True:
            record = RECORDED
        elif record is False:
            record = ()
        unknown = [name for name in record if name not in RECORDED]
        if unknown:
            raise ValueError(f"record: unknown column {unknown[0]!r}; one of {RECORDED}")
        self.recorded = tuple(record)
        self._rows: list[tuple[np.ndarray, dict]] = []  # per pass: (runs, their values)

    # --- stages ----------------------------------------------------------------------------

    def _project(self, Pc: np.ndarray):
        """Perspective (16) with the true camera, as :meth:`app.core.camera.Camera.project`."""
        z = Pc[..., 2].copy()
        behind = ~(z > MIN_DEPTH_M)
        if behind.any():
            Pc = np.where(behind[..., None], np.nan, Pc)
        uv = self._focal * Pc[..., :2] / Pc[..., 2:3]
        px = uv * self._px_per_m + self._centre
        inside = np.all((px >= 0.0) & (px < self._size), axis=-1)
        return px, z, behind, ~behind & ~inside

    def _decompose(self, J: np.ndarray, force_eigh: bool = False):
        """What :func:`~app.control.ibvs.pseudo_inverse_solve` needs of ``J`` (B, k, 6):
        ``(kind, a, b, cond, fault)``: ``kind`` "eigh" (``a, b = V, w`` of the Gram matrix) or
        "inv" (``a = G^-1``); ``cond`` (B,) cond(J) (NaN where not computed; for a singular
        run, the value its stop sentence gives); ``fault`` (B,) a stop code (0: none)."""
        G = np.swapaxes(J, 1, 2) @ J if self._tall else J @ np.swapaxes(J, 1, 2)
        finite = np.isfinite(G).all(axis=(1, 2))
        fault = np.where(finite, 0, _CODE["jacobian_not_finite"]).astype(np.int8)
        if not finite.all():
            G = np.where(finite[:, None, None], G, np.eye(G.shape[1]))
        limit = SINGULAR_CONDITION**2
        if self.solver == "solve" and not force_eigh:
            cond = np.full(J.shape[0], np.nan)
            tr = np.trace(G, axis1=1, axis2=2)
            unclear = finite & ~(tr > 0.0)
            Ginv = np.linalg.inv(np.where(unclear[:, None, None], np.eye(G.shape[1]), G))
            # cond(G) = w_max / w_min <= tr(G) tr(G^-1): below the limit, G is not singular.
            unclear |= finite & ~(tr * np.trace(Ginv, axis1=1, axis2=2) < limit)
            if unclear.any():
                idx = np.flatnonzero(unclear)
                w = np.linalg.eigvalsh(G[idx])
                singular = (w[:, -1] <= 0.0) | (w[:, 0] <= w[:, -1] / limit)
                fault[idx[singular]] = _CODE["singular"]
                cond[idx] = np.sqrt(w[:, -1] / np.maximum(w[:, 0], 1e-300))
                sane = idx[~singular]
                if sane.size:  # the bound was too loose: the exact inverse from the eigenvalues
                    ws, Vs = np.linalg.eigh(G[sane])
                    Ginv[sane] = (Vs / ws[:, None, :]) @ np.swapaxes(Vs, 1, 2)
            return "inv", Ginv, None, cond, fault
        w, V = np.linalg.eigh(G)
        singular = finite & ((w[:, -1] <= 0.0) | (w[:, 0] <= w[:, -1] / limit))
        fault[singular] = _CODE["singular"]
        cond = np.sqrt(w[:, -1] / np.where(singular, np.maximum(w[:, 0], 1e-300), w[:, 0]))
        cond[~finite] = np.nan
        return "eigh", V, w, cond, fault

    @staticmethod
    def _solve(J: np.ndarray, e: np.ndarray, tall: bool, parts) -> np.ndarray:
        """``J+ e`` (B, 6) from :meth:`_decompose`'s parts (eqs 50 and 52)."""
        kind, a, b = parts[:3]
        if kind == "inv":
            if tall:
                return (a @ (np.swapaxes(J, 1, 2) @ e[..., None]))[..., 0]
            return (np.swapaxes(J, 1, 2) @ (a @ e[..., None]))[..., 0]
        V, w = a, b
        Vt = np.swapaxes(V, 1, 2)
        if tall:
            y = (Vt @ (np.swapaxes(J, 1, 2) @ e[..., None]))[..., 0] / w
            return (V @ y[..., None])[..., 0]
        y = (Vt @ e[..., None])[..., 0] / w
        return (np.swapaxes(J, 1, 2) @ (V @ y[..., None]))[..., 0]

    def _stop(self, runs: np.ndarray, kind: str, reasons) -> None:
        """End ``runs`` (indices) with ``kind`` and their sentences (one, or one per run)."""
        if runs.size == 0:
            return
        self.active[runs] = False
        self.stop_kind[runs] = _CODE[kind]
        for j, b in enumerate(runs.tolist()):
            self.stop_reason[b] = reasons if isinstance(reasons, str) else reasons[j]

    def _view_faults(self, runs, px, z, behind, outside) -> np.ndarray:
        """Stop the runs whose view cannot be used (EyeInHandPoints' sentences); the mask of
        those that go on (over ``runs``)."""
        far = z.max(axis=1) > RUNAWAY_DEPTH_M
        bad = behind.any(axis=1) | outside.any(axis=1) | far
        if not bad.any():
            return ~bad
        for j in np.flatnonzero(bad).tolist():
            b = int(runs[j])
            if behind[j].any():
                i = int(np.flatnonzero(behind[j])[0])
                kind = "behind"
                text = (
                    f"point {i} is behind the camera (z = {z[j, i]:.3f} m): it cannot be projected"
                )
            elif outside[j].any():
                i = int(np.flatnonzero(outside[j])[0])
                kind = "outside"
                text = f"feature {i} left the image at ({px[j, i, 0]:.1f}, {px[j, i, 1]:.1f}) px"
            else:
                i = int(np.argmax(z[j]))
                kind = "runaway"
                text = f"diverged: the target is {z[j, i]:.0f} m from the camera"
            self._stop(np.array([b]), kind, text)
        return ~bad

    # --- one pass ----------------------------------------------------------------------------

    def step(self) -> bool:
        """One sample for every run still going; False once all have stopped.

        A run that faults this pass may carry infinities or NaNs through the pass's
        arithmetic before it is masked: no warning is raised for them (its stop says why)."""
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            return self._pass()

    def _pass(self) -> bool:
        k = self.pass_index
        limit = np.flatnonzero(self.active & (self.samples >= self.max_steps))
        for b in limit.tolist():
            self._stop(
                np.array([b]),
                "max_steps",
                f"max_steps ({int(self.max_steps[b])}) reached without converging",
            )
        runs = np.flatnonzero(self.active)
        if runs.size == 0:
            return False
        self.pass_index += 1
        whole = runs.size == self.count
        a = slice(None) if whole else runs  # all runs: views, no gathers

        # 1. sense
        T_world_cam = self.T_world_ee[a] @ self.T_ee_cam[a]
        T_cam_target = inverse_batch(T_world_cam) @ self.T_world_target[a]
        R = T_cam_target[:, :3, :3]
        Pc = self.points_target @ np.swapaxes(R, 1, 2) + T_cam_target[:, None, :3, 3]
        px, z, behind, outside = self._project(Pc)
        go = self._view_faults(runs, px, z, behind, outside)

        # 2. extract (the noise block of sample k; drawn only for runs that saw the target)
        if self._noise is not None:
            slot = k % NOISE_CHUNK
            if slot == 0:
                for b in self._noisy[self.active[self._noisy]].tolist():
                    self._noise[b] = self._rngs[b].standard_normal((NOISE_CHUNK, *px.shape[1:]))
            noise = self.noise_px[a][:, None, None] * self._noise[a, slot]
            measured = np.where((self.noise_px[a] > 0)[:, None, None], px + noise, px)
        else:
            measured = px

        if not go.all():  # the rest of the pass on the runs that saw the target
            keep = np.flatnonzero(go)
            runs = runs[keep]
            if runs.size == 0:
                return bool(self.active.any())
            a = runs
            T_cam_target, px, z, measured = (x[keep] for x in (T_cam_target, px, z, measured))

        # 3. law: u = K J+ e (55) with what the controller believes
        B, n = z.shape
        uv = (measured - self._centre_est[a][:, None]) * self._m_per_px_est[a][:, None]
        e = self._f_desired[a] - uv.reshape(B, 2 * n)
        mode = self.depth_mode[a]
        z_used = np.where(
            (mode == 0)[:, None],
            z,
            np.where((mode == 1)[:, None], self.goal_depth[a], self.depth_value[a][:, None]),
        )
        jac = self.jacobian[a]
        desired = jac == 1
        J = _camera_jacobian(uv, z_used, self._focal_est[a])
        mean = jac == 2
        if mean.any():
            J[mean] = 0.5 * (J[mean] + self._J_goal[a][mean])
        if desired.any():
            J[desired] = self._J_goal[a][desired]
        x = np.empty((B, 6))
        cond = np.empty(B)
        fault = np.zeros(B, dtype=np.int8)
        online = ~desired
        if online.any():
            sel = slice(None) if online.all() else np.flatnonzero(online)
            parts = self._decompose(J[sel])
            x[sel] = self._solve(J[sel], e[sel], self._tall, parts)
            cond[sel], fault[sel] = parts[3], parts[4]
        if desired.any():
            kind, A, W, goal_cond, goal_fault = self._goal_solution
            g = runs[desired]
            sel = np.flatnonzero(desired)
            parts = (kind, A[g], None if W is None else W[g])
            x[sel] = self._solve(J[sel], e[sel], self._tall, parts)
            cond[sel], fault[sel] = goal_cond[g], goal_fault[g]
        screw = self.gain[a][:, None] * x
        ok = fault == 0
        self._stop(
            runs[fault == _CODE["jacobian_not_finite"]], "jacobian_not_finite", _NOT_FINITE_J
        )
        singular = np.flatnonzero(fault == _CODE["singular"])
        self._stop(runs[singular], "singular", [_singular(cond[j]) for j in singular.tolist()])
        finite = np.isfinite(screw).all(axis=1)
        fast = finite & (np.abs(np.where(finite[:, None], screw, 0.0)).max(axis=1) > RUNAWAY_SPEED)
        self._stop(runs[ok & ~finite], "command_not_finite", _NOT_FINITE_U)
        self._stop(runs[ok & fast], "command_runaway", _RUNAWAY_U)
        go = ok & finite & ~fast
        if not go.all():
            keep = np.flatnonzero(go)
            runs = runs[keep]
            if runs.size == 0:
                return bool(self.active.any())
            a = runs
            T_cam_target, px, z, measured, screw, cond = (
                v[keep] for v in (T_cam_target, px, z, measured, screw, cond)
            )
            B = runs.size

        # 4. record, then the convergence stop
        err = self.desired_px[a] - measured
        error_norm = np.sqrt(np.sum((err * err).reshape(B, 2 * n), axis=1))
        if k == 0:
            self.error_norm_first[a] = error_norm
        self.error_norm_last[a] = error_norm
        self.error_norm_max[a] = np.fmax(self.error_norm_max[a], error_norm)
        if self.recorded:
            values = {
                "T_cam_target": T_cam_target,
                "velocity_cam": screw,
                "features_px": measured.reshape(B, 2 * n),
                "error_norm": error_norm,
                "depth": z,
                "condition": cond,
            }
            self._rows.append((runs.copy(), {name: values[name] for name in self.recorded}))
        self.samples[a] += 1
        if self.stop_on_convergence:
            done = error_norm < self.tolerance_px[a]
            if done.any():
                self._stop(runs[done], "converged", "converged")
                keep = np.flatnonzero(~done)
                runs = runs[keep]
                if runs.size == 0:
                    return bool(self.active.any())
                a = runs
                screw = screw[keep]

        # 5. act: the latency line, then the ideal device holds each piece for its duration
        slot = self._pushes % self._ring
        self._history[a, slot] = screw
        self._pushes += 1
        issued = self._pushes - 1 - self._whole[a]  # push index of the command acting now
        held = self._issued(a, issued)
        frac = self._fraction[a]
        period = self.period[a]
        split = frac > 0
        if split.any():
            first = np.flatnonzero(split)
            rows = runs[first] if not isinstance(a, slice) else first
            earlier = self._issued(rows, issued[first] - 1)
            self._apply(rows, earlier, frac[first] * period[first])
        self._apply(a, held, (1.0 - frac) * period)
        return bool(self.active.any())

    def _issued(self, runs, index: np.ndarray) -> np.ndarray:
        """The commands of push ``index`` (per run) from the ring, zeros before the first."""
        valid = index >= 0
        rows = np.arange(self.count)[runs]
        out = self._history[rows, index % self._ring]
        return np.where(valid[:, None], out, 0.0)

    def _apply(self, runs, screw: np.ndarray, duration: np.ndarray) -> None:
        """The ideal device holds ``screw`` (in the believed camera frame) for ``duration``:
        ``T_world_ee <- T_world_ee (T_ee_f exp(v dt)) T_f_ee`` (IdealDevice.apply)."""
        moves = duration > 0
        if not moves.all():
            runs = np.arange(self.count)[runs][moves]
            screw, duration = screw[moves], duration[moves]
        E = exp6_batch(screw * duration[:, None])
        step = (self.T_ee_cam_estimated[runs] @ E) @ self._T_f_inv[runs]
        self.T_world_ee[runs] = self.T_world_ee[runs] @ step

    # --- whole runs and what they recorded ----------------------------------------------------

    def run(self) -> BatchIbvs:
        """Step until every run has stopped; this batch."""
        while self.step():
            pass
        return self

    @property
    def stopped(self) -> np.ndarray:
        return ~self.active

    @property
    def converged(self) -> np.ndarray:
        return self.stop_kind == _CODE["converged"]

    def T_cam_target(self) -> np.ndarray:
        """The true target pose in each camera now (B,4,4)."""
        return inverse_batch(self.T_world_ee @ self.T_ee_cam) @ self.T_world_target

    def column(self, name: str) -> np.ndarray:
        """A recorded column over samples and runs, (S, B, ...) with S the longest run,
        NaN past each run's last sample."""
        if name not in self.recorded:
            raise KeyError(f"column {name!r} was not recorded (record={self.recorded})")
        shape = {
            "T_cam_target": (4, 4),
            "velocity_cam": (6,),
            "features_px": (2 * self.n_points,),
            "depth": (self.n_points,),
        }.get(name, ())
        out = np.full((len(self._rows), self.count, *shape), np.nan)
        for s, (runs, values) in enumerate(self._rows):
            out[s, runs] = values[name]
        return out

    def trace(self, i: int) -> Trace:
        """Run ``i``'s record as the single loop's :class:`~app.sim.trace.Trace` (kind
        ``ibvs``; its ``limited`` is False and ``q`` empty, as the ideal device's)."""
        m = int(self.samples[i])
        cols = {}
        shapes = servo_columns(self.n_points, 0)
        cache = getattr(self, "_column_cache", None)
        if cache is None or cache[0] != len(self._rows):
            cache = (len(self._rows), {name: self.column(name) for name in self.recorded})
            self._column_cache = cache
        for name, shape in shapes.items():
            if name in cache[1]:
                cols[name] = cache[1][name][:m, i].reshape(m, *shape)
            elif name == "features_desired_px":
                cols[name] = np.broadcast_to(self.desired_px[i].reshape(-1), (m, 2 * self.n_points))
            elif name == "limited":
                cols[name] = np.zeros(m, dtype=bool)
            elif name == "q":
                cols[name] = np.zeros((m, 0))
            else:
                cols[name] = np.full((m, *shape), np.nan)
        t = np.arange(m) * self.period[i]
        meta = {
            "tolerance_px": float(self.tolerance_px[i]),
            "goal_T_cam_target": self.goal[i].tolist(),
            "seed": int(self.seed[i]),
            "batch_index": int(i),
        }
        return Trace(t, cols, self.stop_reason[i] or "running", meta, "ibvs")


def _singular(cond: float) -> str:
    return (
        f"the image Jacobian is singular (condition number {cond:.3g}): "
        "the features cannot fix the motion"
    )


_NOT_FINITE_J = "the image Jacobian is not finite (a depth or a feature is NaN or inf)"
_NOT_FINITE_U = "diverged: the commanded velocity is not finite"
_RUNAWAY_U = "diverged: the commanded velocity exceeds 1000 m/s or rad/s"
