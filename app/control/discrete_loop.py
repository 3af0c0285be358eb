"""The servo loop as a discrete-time system with latency (tutorial Section VII).

The tutorial's Section VII: "a visual servo system is a closed-loop discrete-time dynamical
system", sampled at the camera period ``T``, with latency in the loop (integration, pixel
transport, feature extraction, the link to the robot), and "a feedback system including delay
will become unstable as the loop gain is increased". This module is that statement in numbers,
for the proportional law ``u = K J^+ e`` (eq 55) near its goal.

**The linearised loop.** Near the goal the image Jacobian is constant and ``J^+ J = I`` on the
six controlled directions, so each of them is one scalar mode ``e`` of the task error. The
command computed from the image of sample ``k`` is ``u_k = -K e_k`` (a velocity); the device
holds what the latency line (:class:`app.sim.latency.LatencyLine`) gives it over the period, so
that ``e_{k+1} = e_k + T * (the mean command applied over [kT, (k+1)T))``. With ``D`` whole
samples of delay the command applied in period ``k`` is ``u_{k-D}``::

    e_{k+1} = e_k - g e_{k-D}                   g = K T (the gain per sample, "lambda T")

whose characteristic polynomial (put ``e_k = z^k``, divide by ``z^(k-D)``) is::

    p(z) = z^(D+1) - z^D + g                    (degree D + 1)

**Fractional delay** ``D = d + f`` (``d`` whole, ``0 < f < 1``).
:class:`~app.sim.latency.LatencyLine` with ``delay = d + f`` applies, over the period
``[kT, (k+1)T)``, the command of sample ``k - d - 1`` for the first ``f T`` and that of sample
``k - d`` for the remaining ``(1 - f) T`` (its ``push`` returns exactly those two pieces,
``(u_{k-d-1}, f)`` then ``(u_{k-d}, 1 - f)``). The error moves by
``T (f u_{k-d-1} + (1 - f) u_{k-d})`` over the period, so::

    e_{k+1} = e_k - g ((1 - f) e_{k-d} + f e_{k-d-1})
    p(z)    = z^(d+2) - z^(d+1) + g (1 - f) z + g f          (degree d + 2)

At ``f = 0`` this is ``z`` times the whole-delay polynomial (an extra pole at 0), and as
``f -> 1`` it tends to the polynomial of ``d + 1`` whole samples (the same degree): the poles
move continuously with ``D``. (The loop is the sampled one: the error is looked at only at the
samples, where the law is exact for a held command; between samples it moves linearly.)

The loop is stable iff every root of ``p`` lies inside the unit circle, i.e. iff its spectral
radius ``rho(g) = max |z_i|`` is below 1; the error of a mode then decays like ``rho^k``.
:func:`stability_bound` is the largest stable ``g`` (``2 sin(pi / (2 (2 d + 1)))`` for whole
``d``), :func:`fastest_gain` the one with the smallest ``rho`` (``d^d / (d + 1)^(d + 1)``).

The bound is *not* monotone in a fractional delay: below one sample, ``p = z^2 + (g (1 - f) -
1) z + g f`` gives ``g* = min(1/f, 2/(1 - 2 f))`` (``f < 1/2``), ``1/f`` (``f >= 1/2``): 2 at
``f = 0``, 4 at ``f = 1/4``, back to 2 at ``f = 1/2`` and 1 at ``f = 1``. Without delay the
loop goes unstable at ``z = -1`` (the error flips sign each sample); a fraction of the old
command in each period averages two successive, opposite commands and weakens that
alternation. (Between samples the error then swings widely: the sampled loop does not see it.)

**The joint loop in the plant** (:func:`joint_servo_loop_matrix`): the robot's PD joint servo
(lesson 3's dynamic look-and-move) between the command and the motion adds its own states;
the loop's matrix is built from the servo's exact one-joint-period map.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from app.robot.joint_servo import phi_functions

__all__ = [
    "characteristic_polynomial",
    "closed_loop_poles",
    "crossing_frequency",
    "fastest_gain",
    "fastest_pole",
    "first_unstable_gain",
    "joint_servo_loop_matrix",
    "joint_servo_stability_bound",
    "joint_servo_step",
    "numeric_fastest_gain",
    "numeric_stability_bound",
    "root_locus",
    "spectral_radii",
    "spectral_radius",
    "split_delay",
    "stability_bound",
]

# Bisection on rho(g) - 1 ends when the bracket is this narrow, relative to g.
BISECTION_RTOL = 1e-15
# Scanning for the first unstable gain: this many gains, geometrically from SCAN_BOTTOM to the
# largest gain that could be stable (:func:`_largest_possible_bound`).
SCAN_POINTS = 400
SCAN_BOTTOM = 1e-4


def split_delay(delay_frames: float) -> tuple[int, float]:
    """``(d, f)``: the whole samples and the fraction of a sample of ``delay_frames`` [samples],
    as :meth:`app.sim.latency.LatencyLine.set_delay` splits it (``d = floor(D)``, ``f = D - d``).
    ``ValueError`` for a negative or non-finite delay."""
    delay = float(delay_frames)
    if not (math.isfinite(delay) and delay >= 0):
        raise ValueError(f"delay_frames must be a finite number >= 0, got {delay_frames!r}")
    whole = int(math.floor(delay))
    return whole, delay - whole


def characteristic_polynomial(gain_T: float, delay_frames: float) -> np.ndarray:
    """The coefficients of ``p(z)``, highest power first (numpy's ``roots`` order), of the
    linearised loop ``e_{k+1} = e_k - g ((1 - f) e_{k-d} + f e_{k-d-1})`` with ``g = gain_T``
    (``K T``, dimensionless) and ``delay_frames = d + f`` (module docstring, tutorial VII):

    * whole delay (``f = 0``): ``z^(d+1) - z^d + g``;
    * fractional delay: ``z^(d+2) - z^(d+1) + g (1 - f) z + g f``.

    Derivation: put ``e_k = z^k`` in the recursion and divide by ``z^(k-d)`` (whole:
    ``z^(d+1) = z^d - g``) or by ``z^(k-d-1)`` (fractional: the fraction reaches one sample
    further back, ``z^(d+2) = z^(d+1) - g ((1 - f) z + f)``)."""
    d, f = split_delay(delay_frames)
    g = float(gain_T)
    if f == 0.0:
        coeffs = np.zeros(d + 2)
        coeffs[0], coeffs[1] = 1.0, -1.0
        coeffs[-1] += g  # d = 0: z - 1 + g
        return coeffs
    coeffs = np.zeros(d + 3)
    coeffs[0], coeffs[1] = 1.0, -1.0
    coeffs[-2] += g * (1.0 - f)  # d = 0: z^2 - z + g (1 - f) z + g f
    coeffs[-1] += g * f
    return coeffs


def closed_loop_poles(gain_T: float, delay_frames: float) -> np.ndarray:
    """The roots of :func:`characteristic_polynomial` (complex, largest modulus first): the
    closed-loop poles in the z-plane. A mode's error is a sum of ``c_i z_i^k``."""
    poles = np.roots(characteristic_polynomial(gain_T, delay_frames)).astype(complex)
    return poles[np.argsort(-np.abs(poles), kind="stable")]


def spectral_radius(gain_T: float, delay_frames: float) -> float:
    """``rho(g) = max_i |z_i|`` of :func:`closed_loop_poles`: below 1 the loop is stable and
    the error decays like ``rho^k`` (``-1 / ln rho`` samples per e-fold)."""
    return float(np.abs(np.roots(characteristic_polynomial(gain_T, delay_frames))).max())


def spectral_radii(gains_T: np.ndarray, delay_frames: float) -> np.ndarray:
    """:func:`spectral_radius` of many gains per sample at once (for scans and stability
    maps): the eigenvalues of the polynomials' companion matrices, in one batch."""
    gains = np.asarray(gains_T, dtype=float).reshape(-1)
    base = characteristic_polynomial(0.0, delay_frames)
    unit = characteristic_polynomial(1.0, delay_frames) - base  # the part proportional to g
    coeffs = base[None, 1:] + gains[:, None] * unit[None, 1:]  # monic: drop the leading 1
    n = coeffs.shape[1]
    companion = np.zeros((gains.size, n, n))
    companion[:, 0, :] = -coeffs
    companion[:, np.arange(1, n), np.arange(n - 1)] = 1.0
    return np.abs(np.linalg.eigvals(companion)).max(axis=1)


def crossing_frequency(delay_frames: int) -> float:
    """``w = pi / (2 d + 1)`` [rad/sample]: where the poles cross the unit circle at the bound
    for ``d`` whole samples of delay (:func:`stability_bound`); the loop then rings with a
    period of ``2 (2 d + 1)`` samples."""
    d = _whole(delay_frames, "crossing_frequency")
    return math.pi / (2 * d + 1)


def stability_bound(delay_frames: float) -> float:
    """The largest stable gain per sample ``g* = (K T)*`` for ``delay_frames`` of latency:
    the loop is stable for ``0 < K T < g*`` and unstable just above.

    **Whole delay** ``d``: ``g* = 2 sin(pi / (2 (2 d + 1)))``. Derivation: the roots of
    ``p(z) = z^d (z - 1) + g`` move continuously with ``g``. For small ``g > 0`` they are all
    inside the unit circle (one near ``1 - g``, the other ``d`` of modulus ``~ g^(1/d)``), so
    the loop first loses stability at the smallest ``g > 0`` that puts a root *on* the circle.
    There ``z = e^(jw)`` and ``z^d (z - 1) = -g``:

    * modulus: ``|z - 1| = |e^(jw) - 1| = 2 sin(w / 2) = g`` (``0 < w < 2 pi``);
    * argument: ``e^(jw) - 1 = e^(jw/2) (2 j sin(w/2))`` has argument ``w/2 + pi/2``, so
      ``d w + w/2 + pi/2 = pi (mod 2 pi)``, i.e. ``w = pi (1 + 4 m) / (2 d + 1)``, m whole.

    The smallest ``g = 2 sin(w / 2)`` over these ``w`` (``sin(w/2)`` is smallest for the ``w``
    nearest 0 or 2 pi) is at ``w = pi / (2 d + 1)`` and its mirror ``2 pi - w`` (``m = 0`` and
    ``m = d``: the conjugate pair), which gives the bound; ``w = 0`` (z = 1) needs ``g = 0``.
    (d = 0: ``g* = 2``, the pole ``1 - g`` at -1; d = 1: ``g* = 1``, ``z^2 - z + 1``.) The
    crossing is outward (the tests check ``rho > 1`` just above it).

    **Fractional delay**: :func:`numeric_stability_bound` (bisection on
    :func:`spectral_radius`)."""
    d, f = split_delay(delay_frames)
    if f == 0.0:
        return 2.0 * math.sin(math.pi / (2.0 * (2 * d + 1)))
    return numeric_stability_bound(delay_frames)


def numeric_stability_bound(delay_frames: float) -> float:
    """The first gain per sample at which :func:`spectral_radius` reaches 1, found numerically
    for any delay (whole or fractional): :func:`first_unstable_gain` on ``(0, top]``, where no
    gain above ``top`` (:func:`_largest_possible_bound`) can be stable.

    It assumes only that the loop is stable for small ``g > 0`` (the pole near ``1 - g``,
    module docstring) and returns the *first* loss of stability as ``g`` rises."""
    return first_unstable_gain(
        lambda g: spectral_radius(g, delay_frames), _largest_possible_bound(delay_frames)
    )


def first_unstable_gain(radius: Callable[[float], float], top: float) -> float:
    """The smallest gain ``g`` in ``(0, top]`` with ``radius(g) >= 1``: a scan of
    :data:`SCAN_POINTS` gains spaced geometrically from :data:`SCAN_BOTTOM` to ``top`` for the
    first unstable one, then bisection between it and the last stable one down to a bracket of
    :data:`BISECTION_RTOL` (relative). ``ValueError`` if every scanned gain is stable."""
    low, high = 0.0, float("nan")
    for g in np.geomspace(SCAN_BOTTOM, top, SCAN_POINTS):
        if radius(g) >= 1.0:
            high = float(g)
            break
        low = float(g)
    else:
        raise ValueError(f"the loop is stable for every gain per sample up to {top:g}")
    if low == 0.0:  # the first scanned gain is already unstable: search below it
        low = high
        while radius(low) >= 1.0:
            low *= 0.5
    while high - low > BISECTION_RTOL * high:
        mid = 0.5 * (low + high)
        if mid in (low, high):
            break
        if radius(mid) < 1.0:
            low = mid
        else:
            high = mid
    return 0.5 * (low + high)


def _largest_possible_bound(delay_frames: float) -> float:
    """A gain per sample above which no loop of this delay is stable: the product of the roots
    of ``p`` has modulus ``g`` (whole ``d >= 1``) or ``g f`` (fractional), and must be below 1;
    at ``d = 0`` the one pole is ``1 - g``, stable for ``g < 2``."""
    d, f = split_delay(delay_frames)
    if f == 0.0:
        return 2.0 if d == 0 else 1.0
    return 1.0 / f


def fastest_pole(delay_frames: int) -> float:
    """``d / (d + 1)``: the repeated real pole at :func:`fastest_gain`, which is then also the
    smallest spectral radius any gain can give (d whole)."""
    d = _whole(delay_frames, "fastest_pole")
    return d / (d + 1.0)


def fastest_gain(delay_frames: float) -> float:
    """The gain per sample that makes the loop fastest (the smallest spectral radius).

    **Whole delay** ``d``: ``g_f = d^d / (d + 1)^(d + 1)`` (``0^0 = 1``: deadbeat ``g = 1``
    at ``d = 0``), which puts a double pole at ``r = d / (d + 1)``, and ``rho(g_f) = r``.

    *Why it is the minimum.* ``p(z) = z^(d+1) - z^d + g`` has the derivative
    ``p'(z) = z^(d-1) ((d + 1) z - d)``, whose roots are 0 and ``r = d / (d + 1)``, whatever
    ``g``. By the Gauss-Lucas theorem the roots of ``p'`` lie in the convex hull of the roots
    of ``p``, which lies in the closed disc ``|z| <= rho(g)``; so ``r <= rho(g)`` for *every*
    gain. Equality needs ``r`` on the circle ``|z| = rho(g)`` and in the convex hull of points
    of the disc: the circle is strictly convex, so ``r`` must be one of the roots, i.e.
    ``p(r) = 0``, ``g = r^d (1 - r) = d^d / (d + 1)^(d + 1)`` (then ``p(r) = p'(r) = 0``: a
    double root). Conversely at that gain, with ``z = r w``::

        p(r w) (d + 1) / r^d = d w^(d+1) - (d + 1) w^d + 1 = (w - 1)^2 (1 + 2 w + ... + d w^(d-1))

    and by the Enestrom-Kakeya theorem (positive, increasing coefficients ``1, 2, ..., d``) the
    other roots satisfy ``|w| <= max_k k / (k + 1) = (d - 1) / d < 1``: they lie strictly
    inside ``|z| < r``. So ``rho(g_f) = r``, the smallest possible, at this gain only. Below
    ``g_f`` the real pole near 1 is slower; above it the pair splits into complex poles that
    move out towards the unit circle (overshoot and ringing).

    **Fractional delay**: :func:`numeric_fastest_gain` (no such closed form)."""
    d, f = split_delay(delay_frames)
    if f == 0.0:
        return d**d / (d + 1.0) ** (d + 1)
    return numeric_fastest_gain(delay_frames)


def numeric_fastest_gain(delay_frames: float, points: int = 2001) -> float:
    """The gain per sample that minimises :func:`spectral_radius` for any delay, numerically:
    a scan of ``points`` gains on ``(0, g*)`` (:func:`numeric_stability_bound`), then a
    golden-section search on the scan's neighbourhood of its best gain (``rho`` has a sharp,
    V-shaped minimum where two real poles meet)."""
    top = numeric_stability_bound(delay_frames)
    gains = np.linspace(0.0, top, points)[1:-1]
    i = int(np.argmin(spectral_radii(gains, delay_frames)))
    a = float(gains[max(i - 1, 0)])
    b = float(gains[min(i + 1, gains.size - 1)])
    phi = (math.sqrt(5.0) - 1.0) / 2.0
    c, e = b - phi * (b - a), a + phi * (b - a)
    fc, fe = spectral_radius(c, delay_frames), spectral_radius(e, delay_frames)
    while b - a > 1e-12 * b:
        if fc < fe:
            b, e, fe = e, c, fc
            c = b - phi * (b - a)
            fc = spectral_radius(c, delay_frames)
        else:
            a, c, fc = c, e, fe
            e = a + phi * (b - a)
            fe = spectral_radius(e, delay_frames)
    return 0.5 * (a + b)


def root_locus(delay_frames: float, gains: np.ndarray) -> np.ndarray:
    """The closed-loop poles along a sequence of gains per sample: an array (len(gains),
    degree) of complex poles, column j one branch of the locus (each row's poles are matched
    to the previous row's, nearest first, so that a column can be drawn as a line). At
    ``g = 0`` the branches start at the open-loop poles: 1 and ``d`` (or ``d + 1``) at 0."""
    gains = np.asarray(gains, dtype=float).reshape(-1)
    rows: list[np.ndarray] = []
    for g in gains:
        poles = np.roots(characteristic_polynomial(g, delay_frames)).astype(complex)
        if rows:
            poles = _match(rows[-1], poles)
        rows.append(poles)
    return np.array(rows)


def _match(previous: np.ndarray, poles: np.ndarray) -> np.ndarray:
    """``poles`` reordered so that each takes the place of the nearest free ``previous`` pole
    (greedy, closest pairs first)."""
    distance = np.abs(previous[:, None] - poles[None, :])
    out = np.empty_like(poles)
    free_prev, free_new = set(range(previous.size)), set(range(poles.size))
    for flat in np.argsort(distance, axis=None, kind="stable"):
        i, j = divmod(int(flat), poles.size)
        if i in free_prev and j in free_new:
            out[i] = poles[j]
            free_prev.discard(i)
            free_new.discard(j)
            if not free_new:
                break
    return out


def _whole(delay_frames: float, name: str) -> int:
    d, f = split_delay(delay_frames)
    if f != 0.0:
        raise ValueError(f"{name} has a closed form for whole delays only, got {delay_frames}")
    return d


# --- the joint loop in the plant (lesson 3's dynamic look-and-move) ----------------------------


def joint_servo_step(
    natural_frequency: float, damping_ratio: float, joint_period: float, friction_rate: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of one joint period ``h`` of a PD joint servo with velocity feed-forward
    (:mod:`app.robot.joint_servo`: ``tau = Kp (q_ref - q) + Kd (dq_ref - q')``, ``Kp = I wn^2``,
    ``Kd = 2 zeta wn I - b``, the plant ``I q'' + b q' = tau`` integrated exactly under the
    held torque) tracking the ramp ``q_ref += v h`` of a held velocity reference ``v``, on the
    state ``[p, e, s]`` (``p = q_ref - e = q`` the position, ``e = q_ref - q``, ``s = q'``);
    ``natural_frequency`` is ``wn`` [rad/s], ``damping_ratio`` ``zeta``, ``joint_period`` ``h``
    [s]::

        [p, e, s]_+ = A [p, e, s] + B v

    It is the affine map of :meth:`app.robot.joint_servo.JointSim._servo_affine` on
    ``(e, w = v - s)``, ``e+ = a11 e + a12 w + (h - P) v``, ``w+ = a21 e + a22 w + (1 - D) v``,
    rewritten on the joint speed ``s`` (continuous when ``v`` changes, while ``w`` jumps), with
    the position ``p+ = q_ref + v h - e+``::

        p+ = p + (1 - a11) e + a12 s + (P - a12) v
        e+ = a11 e - a12 s + (a12 + h - P) v
        s+ = -a21 e + a22 s + (D - a22) v

    where (per unit inertia) ``P = h phi1(x)``, ``Q = h^2 phi2(x)``, ``D = e^-x``,
    ``V = h phi1(x)``, ``x = b h / I`` (``friction_rate = b / I`` [1/s]), ``a11 = 1 - Q Kp``,
    ``a12 = P - Q Kd``, ``a21 = -V Kp``, ``a22 = D - V Kd``."""
    h = float(joint_period)
    x = float(friction_rate) * h
    phi1, phi2 = (float(v) for v in phi_functions(np.array(x)))
    P, Q, D, V = h * phi1, h * h * phi2, math.exp(-x), h * phi1
    kp = natural_frequency**2  # Kp / I [1/s^2]
    kd = 2.0 * damping_ratio * natural_frequency - friction_rate  # Kd / I [1/s]
    a11, a12, a21, a22 = 1.0 - Q * kp, P - Q * kd, -V * kp, D - V * kd
    A = np.array([[1.0, 1.0 - a11, a12], [0.0, a11, -a12], [0.0, -a21, a22]])
    B = np.array([P - a12, a12 + h - P, D - a22])
    return A, B


def joint_servo_loop_matrix(
    gain_T: float,
    delay_frames: float,
    period: float,
    joint_period: float,
    natural_frequency: float,
    damping_ratio: float,
    friction_rate: float = 0.0,
) -> np.ndarray:
    """The camera-period map of one mode of the visual loop with the joint servo in the plant
    (dynamic look-and-move, tutorial Section III, Figs. 3-4, as lesson 3 runs it).

    The law's command ``u_k = -(g / T) p_k`` (``g = gain_T``) is the joint servo's held
    velocity reference, through the latency line (module docstring): for ``D = d + f`` the
    command of sample ``k - d - 1`` for the first ``round(f N)`` joint periods and that of
    ``k - d`` for the rest of the ``N = round(T / h)`` (the act stage rounds the pieces on the
    joints' clock). Each piece of ``n`` joint periods maps ``x = [p, e, s]`` to
    ``A^n x + (sum_{i<n} A^i B) v`` (:func:`joint_servo_step`); the state is ``x`` and the
    ``m`` latest commands ``u_{k-1}, ..., u_{k-m}`` (``m = d``, or ``d + 1`` with a fraction).

    The linearisation holds when every joint has the same ``wn`` and ``zeta``, which
    :func:`app.robot.joint_servo.design_pd` gives, and the same ``friction_rate = b / I``
    (the Panda's differ, but ``b / I < 0.5`` [1/s] against ``2 zeta wn ~ 88`` [1/s]): then the
    task-space velocity is the same filter of the commanded screw as each joint's, and each
    controlled direction of the image task is one such mode. As ``wn -> infinity`` the map
    tends to ``p_{k+1} = p_k + T (applied command)``: the ideal device of
    :func:`characteristic_polynomial`."""
    return _JointServoLoop(
        delay_frames, period, joint_period, natural_frequency, damping_ratio, friction_rate
    ).matrix(gain_T)


class _JointServoLoop:
    """:func:`joint_servo_loop_matrix` with what does not depend on the gain computed once:
    each piece's ``A^n`` and ``sum_{i<n} A^i B``."""

    def __init__(self, delay_frames, period, joint_period, natural_frequency, damping_ratio,
                 friction_rate):  # fmt: skip
        d, f = split_delay(delay_frames)
        steps = int(round(period / joint_period))
        if steps < 1:
            raise ValueError("the camera period must be at least one joint period")
        first = int(round(f * steps)) if f > 0 else 0
        pieces = [(d + 1, first), (d, steps - first)] if f > 0 else [(d, steps)]
        self.period = float(period)
        self.memory = d + 1 if f > 0 else d  # the commands the state keeps
        self.size = 3 + self.memory
        A, B = joint_servo_step(natural_frequency, damping_ratio, joint_period, friction_rate)
        self.pieces = []  # (ago, A^n, Gamma_n)
        for ago, n in pieces:
            power, gamma = np.eye(3), np.zeros(3)
            for _ in range(n):
                gamma = gamma + power @ B
                power = A @ power
            if n:
                self.pieces.append((ago, power, gamma))

    def command(self, ago: int, gain_T: float) -> np.ndarray:
        """The row that reads ``u_{k-ago}`` from the state (``u_k = -(g / T) p_k``)."""
        row = np.zeros(self.size)
        if ago == 0:
            row[0] = -gain_T / self.period
        else:
            row[3 + ago - 1] = 1.0
        return row

    def matrix(self, gain_T: float) -> np.ndarray:
        x_rows = np.zeros((3, self.size))
        x_rows[:, :3] = np.eye(3)
        for ago, power, gamma in self.pieces:
            x_rows = power @ x_rows + np.outer(gamma, self.command(ago, gain_T))
        M = np.zeros((self.size, self.size))
        M[:3] = x_rows
        if self.memory:
            M[3] = self.command(0, gain_T)
            for i in range(1, self.memory):
                M[3 + i, 3 + i - 1] = 1.0
        return M

    def radius(self, gain_T: float) -> float:
        return float(np.abs(np.linalg.eigvals(self.matrix(gain_T))).max())


def joint_servo_stability_bound(
    delay_frames: float,
    period: float,
    joint_period: float,
    natural_frequency: float,
    damping_ratio: float,
    friction_rate: float = 0.0,
    top: float = 10.0,
) -> float:
    """The largest stable gain per sample of :func:`joint_servo_loop_matrix` (the first gain
    whose spectral radius reaches 1, :func:`first_unstable_gain` on ``(0, top]``)."""
    loop = _JointServoLoop(
        delay_frames, period, joint_period, natural_frequency, damping_ratio, friction_rate
    )
    return first_unstable_gain(loop.radius, top)
