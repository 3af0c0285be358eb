"""Joint-level dynamics of the arm and its PD joint servo (tutorial Section III, Figs. 3-6).

**The plant.** Each joint j is a second-order system driven by its torque::

    I_j q''_j + b_j q'_j = tau_j        I [kg m^2], b [N m s/rad], tau [N m], q [rad]

decoupled, with constant inertia and gravity compensated: what the servo of one geared joint
sees near one posture. The torque is held constant over each joint period ``h`` (zero-order
hold) and the plant is integrated *exactly* over it (:meth:`JointPlant.discretise`). Joint
position limits are hard stops (the joint stops there); torques saturate at ``torque_limit``.

**The joint servo**, at rate ``1/h`` (PD on the position error with velocity feed-forward)::

    tau = Kp (q_ref - q) + Kd (dq_ref - q')

closes each joint into ``I q'' + (b + Kd) q' + Kp q = Kp q_ref + Kd dq_ref``: a second-order
system with natural frequency ``wn = sqrt(Kp / I)`` and damping ratio
``zeta = (b + Kd) / (2 sqrt(Kp I))``. :func:`design_pd` picks ``Kp, Kd`` for a wanted
``(wn, zeta)``; :func:`step_response`, :func:`overshoot` and :func:`peak_time` are the textbook
formulas the sampled loop is checked against (they hold as ``wn h -> 0``).

Arrays are per joint, shape ``(n,)``; the state may carry leading dimensions (several runs at
once) and everything broadcasts over them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "JointLog",
    "JointPlant",
    "JointSim",
    "PdGains",
    "ZohStep",
    "damping_ratio",
    "design_pd",
    "natural_frequency",
    "overshoot",
    "panda_joint_plant",
    "peak_time",
    "phi_functions",
    "sampled_equivalent",
    "step_response",
]


def phi_functions(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``phi1 = (1 - e^-x) / x`` and ``phi2 = (x - 1 + e^-x) / x^2``, accurate for small x."""
    x = np.asarray(x, dtype=float)
    small = x < 1e-4
    xs = np.where(small, 1.0, x)  # no division by zero in the branch not taken
    phi1 = np.where(small, 1.0 - x / 2.0 + x * x / 6.0, -np.expm1(-xs) / xs)
    phi2 = np.where(small, 0.5 - x / 6.0 + x * x / 24.0, (xs + np.expm1(-xs)) / (xs * xs))
    return phi1, phi2


@dataclass(frozen=True)
class ZohStep:
    """The exact one-period map of the plant under a held torque::

    q'_+ = decay q' + vel_per_torque tau,   q_+ = q + pos_per_vel q' + pos_per_torque tau
    """

    h: float  # [s] joint period
    decay: np.ndarray  # e^(-b h / I)
    vel_per_torque: np.ndarray  # [rad/s per N m]
    pos_per_vel: np.ndarray  # [s]
    pos_per_torque: np.ndarray  # [rad per N m]


@dataclass(frozen=True)
class JointPlant:
    """The joints' dynamics (see the module docstring); all arrays (n,)."""

    inertia: np.ndarray  # I [kg m^2]
    damping: np.ndarray  # b, viscous friction [N m s/rad]
    torque_limit: np.ndarray  # [N m], |tau| is clipped to it
    lower: np.ndarray  # [rad] hard stops
    upper: np.ndarray  # [rad]

    def __post_init__(self) -> None:
        for name in ("inertia", "damping", "torque_limit", "lower", "upper"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=float))
        if not np.all(self.inertia > 0):
            raise ValueError("every joint inertia must be positive")
        if not np.all(self.damping >= 0) or not np.all(self.torque_limit > 0):
            raise ValueError("friction must be >= 0 and torque limits > 0")

    @property
    def n(self) -> int:
        return self.inertia.size

    def discretise(self, h: float) -> ZohStep:
        """The exact zero-order-hold step over ``h`` [s] of ``I q'' + b q' = tau``.

        With ``x = b h / I``: ``q'_+ = e^-x q' + h phi1(x) tau / I`` and
        ``q_+ = q + h phi1(x) q' + h^2 phi2(x) tau / I`` (b = 0 gives the double integrator).
        """
        if not h > 0:
            raise ValueError(f"the joint period must be positive, got {h}")
        x = self.damping * h / self.inertia
        phi1, phi2 = phi_functions(x)
        return ZohStep(
            h=float(h),
            decay=np.exp(-x),
            vel_per_torque=h * phi1 / self.inertia,
            pos_per_vel=h * phi1,
            pos_per_torque=h * h * phi2 / self.inertia,
        )


@dataclass(frozen=True)
class PdGains:
    """Joint servo gains, (n,) each."""

    kp: np.ndarray  # [N m / rad]
    kd: np.ndarray  # [N m s / rad]


def design_pd(plant: JointPlant, bandwidth_hz: float, zeta: float) -> PdGains:
    """``Kp = I wn^2``, ``Kd = 2 zeta wn I - b`` with ``wn = 2 pi bandwidth_hz`` [rad/s].

    Every joint then has the same ``wn`` and ``zeta`` (see :func:`natural_frequency`,
    :func:`damping_ratio`). Raises ``ValueError`` if a joint's friction alone damps more than
    asked (``Kd`` would be negative).
    """
    if not bandwidth_hz > 0 or not zeta > 0:
        raise ValueError("the joint bandwidth and damping ratio must be positive")
    wn = 2.0 * np.pi * bandwidth_hz
    kd = 2.0 * zeta * wn * plant.inertia - plant.damping
    if np.any(kd < 0):
        raise ValueError(f"damping ratio {zeta:g} is below what friction alone gives")
    return PdGains(kp=plant.inertia * wn * wn, kd=kd)


def natural_frequency(plant: JointPlant, gains: PdGains) -> np.ndarray:
    """``wn = sqrt(Kp / I)`` [rad/s] of each closed joint loop (continuous time)."""
    return np.sqrt(gains.kp / plant.inertia)


def damping_ratio(plant: JointPlant, gains: PdGains) -> np.ndarray:
    """``zeta = (b + Kd) / (2 sqrt(Kp I))`` of each closed joint loop (continuous time)."""
    return (plant.damping + gains.kd) / (2.0 * np.sqrt(gains.kp * plant.inertia))


def overshoot(zeta: float) -> float:
    """Peak overshoot of the unit step of ``wn^2 / (s^2 + 2 zeta wn s + wn^2)``, as a fraction.

    ``exp(-pi zeta / sqrt(1 - zeta^2))`` for ``zeta < 1``, else 0.
    """
    if zeta >= 1.0:
        return 0.0
    return float(np.exp(-np.pi * zeta / np.sqrt(1.0 - zeta * zeta)))


def peak_time(wn: float, zeta: float) -> float:
    """Time of the first peak [s], ``pi / (wn sqrt(1 - zeta^2))``; inf for ``zeta >= 1``."""
    if zeta >= 1.0:
        return float("inf")
    return float(np.pi / (wn * np.sqrt(1.0 - zeta * zeta)))


def step_response(t: np.ndarray, wn: float, zeta: float) -> np.ndarray:
    """The unit step response of ``wn^2 / (s^2 + 2 zeta wn s + wn^2)`` at times ``t`` [s]."""
    t = np.asarray(t, dtype=float)
    if zeta < 1.0:
        wd = wn * np.sqrt(1.0 - zeta * zeta)
        return 1.0 - np.exp(-zeta * wn * t) * (
            np.cos(wd * t) + zeta / np.sqrt(1.0 - zeta * zeta) * np.sin(wd * t)
        )
    if zeta == 1.0:
        return 1.0 - np.exp(-wn * t) * (1.0 + wn * t)
    r = np.sqrt(zeta * zeta - 1.0)
    s1, s2 = -wn * (zeta - r), -wn * (zeta + r)
    return 1.0 + (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s1 - s2)


def sampled_equivalent(wn: float, zeta: float, h: float) -> tuple[float, float]:
    """``(wn', zeta')`` of the PD loop sampled at period ``h``, to first order in ``wn h``.

    Measuring at the start of each period and holding the torque acts like a delay of
    ``h/2`` on both terms: ``I s^2 + b s + (Kp + Kd s) e^(-s h/2) = 0`` gives, to first order,
    ``(I - Kd h/2) s^2 + (b + Kd - Kp h/2) s + Kp = 0``, so (with ``Kd = 2 zeta wn I - b``,
    ``b`` small) ``wn' = wn (1 + zeta wn h / 2)`` and
    ``zeta' = zeta - wn h / 4 + zeta^2 wn h / 2``: sampling takes damping away.
    """
    x = wn * h
    return wn * (1.0 + zeta * x / 2.0), zeta - x / 4.0 + zeta * zeta * x / 2.0


def panda_joint_plant(
    model, q: np.ndarray, friction: float | np.ndarray | None = None
) -> JointPlant:
    """The Panda's joints near posture ``q``: the plant the joint servo sees.

    ``I_j`` is the diagonal of the joint-space inertia matrix ``M(q)`` (pinocchio's CRBA,
    example-robot-data's inertial parameters) plus the model's rotor armature; ``b_j`` the
    URDF's joint damping unless ``friction`` [N m s/rad] is given; torque limits and hard
    stops are the model's. Coupling (off-diagonal M), Coriolis terms and gravity (assumed
    compensated by the robot) are left out.
    """
    import pinocchio as pin

    data = model.createData()
    M = pin.crba(model, data, np.asarray(q, dtype=float))
    inertia = np.diag(M).copy() + np.asarray(model.armature, dtype=float)
    b = np.asarray(model.damping, dtype=float) if friction is None else friction
    return JointPlant(
        inertia=inertia,
        damping=np.broadcast_to(np.asarray(b, dtype=float), inertia.shape).copy(),
        torque_limit=np.asarray(model.effortLimit, dtype=float).copy(),
        lower=np.asarray(model.lowerPositionLimit, dtype=float).copy(),
        upper=np.asarray(model.upperPositionLimit, dtype=float).copy(),
    )


@dataclass
class JointLog:
    """Joint-rate samples of one stretch of simulation: row i is the state at ``t[i]`` and the
    torque held over ``[t[i], t[i] + h)``."""

    t: np.ndarray  # (m,) [s]
    q: np.ndarray  # (m, ..., n) [rad]
    qd: np.ndarray  # (m, ..., n) [rad/s]
    tau: np.ndarray  # (m, ..., n) [N m]
    saturated: bool = False  # some torque was clipped to its limit
    stopped_at_limit: tuple[int, ...] = ()  # joints that hit a hard stop


class JointSim:
    """The joints in time: state ``q, qd`` (shape (..., n)), advanced one joint period at a
    time with the exact :class:`ZohStep` of ``plant``."""

    def __init__(self, plant: JointPlant, q0: np.ndarray, joint_period: float = 1e-3):
        self.plant = plant
        self.q = np.array(q0, dtype=float)
        self.qd = np.zeros_like(self.q)
        self.t = 0.0  # [s]
        self._hit = np.zeros(plant.n, bool)  # joints that hit a stop in the current stretch
        self.set_period(joint_period)

    def set_period(self, joint_period: float) -> None:
        self.zoh = self.plant.discretise(joint_period)

    @property
    def h(self) -> float:
        return self.zoh.h

    def _advance(self, tau: np.ndarray) -> bool:
        """One period under the (already saturated) torque; True if a joint hit a stop."""
        z = self.zoh
        self.q = self.q + z.pos_per_vel * self.qd + z.pos_per_torque * tau
        self.qd = z.decay * self.qd + z.vel_per_torque * tau
        p = self.plant
        out = (self.q < p.lower) | (self.q > p.upper)
        if out.any():
            self.q = np.clip(self.q, p.lower, p.upper)
            self.qd = np.where(out, 0.0, self.qd)
            self._hit |= np.any(out.reshape(-1, p.n), axis=0)
            return True
        return False

    def _run(self, n_steps: int, torque) -> JointLog:
        p = self.plant
        shape = (n_steps, *self.q.shape)
        log = JointLog(np.empty(n_steps), np.empty(shape), np.empty(shape), np.empty(shape))
        self._hit = np.zeros(p.n, bool)
        lim = p.torque_limit
        saturated = False
        for i in range(n_steps):
            tau = torque(i)
            clipped = np.clip(tau, -lim, lim)
            saturated |= bool(np.any(clipped != tau))
            log.t[i] = self.t
            log.q[i] = self.q
            log.qd[i] = self.qd
            log.tau[i] = clipped
            self._advance(clipped)
            self.t += self.zoh.h
        log.saturated = saturated
        log.stopped_at_limit = tuple(int(j) for j in np.flatnonzero(self._hit))
        return log

    def _within_stops(self, q: np.ndarray) -> bool:
        return bool(np.all(q >= self.plant.lower) and np.all(q <= self.plant.upper))

    def hold_torque(self, tau: np.ndarray, n_steps: int, fast: bool = True) -> JointLog:
        """``n_steps`` joint periods under the constant torque ``tau`` [N m] (no servo).

        ``fast``: the exact solution at every period at once (a constant torque over ``k h``
        is one zero-order-hold step of length ``k h``); the period-by-period loop is used
        when a joint would reach a hard stop. Both give the same states to rounding.
        """
        tau = np.asarray(tau, dtype=float)
        if fast:
            log = self._hold_closed_form(tau, n_steps)
            if log is not None:
                return log
        return self._run(n_steps, lambda i: tau)

    def _hold_closed_form(self, tau: np.ndarray, n_steps: int) -> JointLog | None:
        p = self.plant
        lim = p.torque_limit
        clipped = np.clip(tau, -lim, lim)
        elapsed = self.zoh.h * np.arange(n_steps + 1).reshape(-1, *([1] * self.q.ndim))
        phi1, phi2 = phi_functions(p.damping * elapsed / p.inertia)
        accel = clipped / p.inertia
        q = self.q + elapsed * phi1 * self.qd + elapsed**2 * phi2 * accel
        if not self._within_stops(q):
            return None
        qd = np.exp(-p.damping * elapsed / p.inertia) * self.qd + elapsed * phi1 * accel
        t0 = self.t
        self.q, self.qd = q[-1].copy(), qd[-1].copy()
        self.t = t0 + n_steps * self.zoh.h
        tau_log = np.broadcast_to(clipped, q[:-1].shape).copy()
        log = JointLog(t0 + elapsed.reshape(-1)[:-1], q[:-1], qd[:-1], tau_log)
        log.saturated = bool(np.any(clipped != tau))
        return log

    def servo(
        self,
        gains: PdGains,
        q_ref: np.ndarray,
        dq_ref: np.ndarray,
        n_steps: int,
        fast: bool = True,
    ) -> tuple[JointLog, np.ndarray]:
        """``n_steps`` periods of the PD servo tracking ``q_ref + dq_ref (t - t0)``.

        The reference advances by ``dq_ref h`` each period (a held velocity reference,
        integrated into the position set-point); returns the log and the final ``q_ref``.
        ``fast``: the same recursion written on the tracking errors ``e = q_r - q``,
        ``w = q'_r - q'`` (an affine map per period, torques and states computed after);
        the period-by-period loop is used if a torque saturates or a joint reaches a stop.
        """
        q_ref = np.array(q_ref, dtype=float)
        dq_ref = np.asarray(dq_ref, dtype=float)
        kp, kd = gains.kp, gains.kd
        step = dq_ref * self.zoh.h  # [rad] the set-point's advance per joint period
        if fast:
            log = self._servo_affine(gains, q_ref, dq_ref, n_steps)
            if log is not None:
                return log, q_ref + n_steps * step
        log = self._run(
            n_steps, lambda i: kp * (q_ref + i * step - self.q) + kd * (dq_ref - self.qd)
        )
        return log, q_ref + n_steps * step

    def _servo_affine(
        self, gains: PdGains, q_ref: np.ndarray, v: np.ndarray, n_steps: int
    ) -> JointLog | None:
        """With ``tau = Kp e + Kd w`` and the ZOH step ``(P, Q, D, V)``::

        e+ = (1 - Q Kp) e + (P - Q Kd) w + (h - P) v
        w+ = -V Kp e + (D - V Kd) w + (1 - D) v
        """
        z, p = self.zoh, self.plant
        kp, kd = gains.kp, gains.kd
        P, Q, D, V = z.pos_per_vel, z.pos_per_torque, z.decay, z.vel_per_torque
        a11, a12, c1 = 1.0 - Q * kp, P - Q * kd, (z.h - P) * v
        a21, a22, c2 = -V * kp, D - V * kd, (1.0 - D) * v
        shape = (n_steps + 1, *self.q.shape)
        E, W = np.empty(shape), np.empty(shape)
        e, w = q_ref - self.q, v - self.qd
        for i in range(n_steps + 1):
            E[i], W[i] = e, w
            e, w = a11 * e + a12 * w + c1, a21 * e + a22 * w + c2
        tau = kp * E[:-1] + kd * W[:-1]
        if np.any(np.abs(tau) > p.torque_limit):
            return None
        steps = np.arange(n_steps + 1).reshape(-1, *([1] * self.q.ndim))
        q = q_ref + steps * (v * z.h) - E
        if not self._within_stops(q):
            return None
        qd = v - W
        t0 = self.t
        self.q, self.qd = q[-1].copy(), qd[-1].copy()
        self.t = t0 + n_steps * z.h
        return JointLog(t0 + z.h * np.arange(n_steps), q[:-1], qd[:-1], tau)
