"""ViSP's gain schedules for the resolved-rate law (55): the adaptive gain and the continuous start.

ViSP's ``vpServo`` (``modules/vs/src/vpServo.cpp``) computes, for an eye-in-hand camera,
``e1 = J1^+ (s - s*)`` (its "primary task", a camera displacement [m, rad]) and then

* ``computeControlLaw()``: ``v = -lambda(e1) e1``;
* ``computeControlLaw(t)`` ("continuous sequencing", Mansard and Chaumette 2007, eq 17):
  ``v = -lambda(e1) e1 + lambda(e1) e1_initial exp(-mu t)``, where ``e1_initial`` is ``e1``
  at the first call (or at a call with ``t == 0``), ``mu`` defaults to 4, and ``t`` [s] is
  what the caller passes: ViSP's tutorial-ibvs-4pts-plotter-continuous-gain-adaptive.cpp
  passes ``iter * robot.getSamplingTime()``, the sample count times the period.

``lambda(e1)`` is ``vpAdaptiveGain::operator()(const vpColVector &x)``, the gain of
:func:`adaptive_gain` at ``||e1||_inf``: the gain is evaluated on the velocity-space error
``J^+ e``, never on the feature error, and the *same* gain multiplies both terms of the
continuous start. In this course's sign (:mod:`app.control.ibvs`: ``e = f_d - f``, ``J`` the
camera-motion Jacobian) ``x = J^+ e = -e1``, so ViSP's law reads ``u = lambda(x) x -
lambda(x) x(0) exp(-mu t)``.
"""

from __future__ import annotations

import math

import numpy as np

from app.core.choice import Choice

__all__ = [
    "GAIN_SCHEDULE_CHOICES",
    "VISP_TUTORIAL_GAIN",
    "VISP_TUTORIAL_MU",
    "GainSchedule",
    "adaptive_gain",
    "continuous_start",
    "velocity_error_norm",
]

VISP_TUTORIAL_GAIN = (4.0, 0.4, 30.0)  # vpAdaptiveGain lambda(4, 0.4, 30) of tutorial-boost-vs
VISP_TUTORIAL_MU = 4.0  # [1/s] vpServo's default mu (its constructor's mu(4))


class GainSchedule(Choice):
    """How the gain K of u = K J+ e is chosen at each sample."""

    CONSTANT = "constant"  # K = gain
    ADAPTIVE = "adaptive"  # K = lambda(||J+ e||_inf), ViSP's vpAdaptiveGain


GAIN_SCHEDULE_CHOICES = tuple(m.value for m in GainSchedule)


def adaptive_gain(
    x: float, gain_at_zero: float, gain_at_infinity: float, slope_at_zero: float
) -> float:
    """ViSP's ``vpAdaptiveGain`` (``initStandard`` then ``value_const``), [1/s]:

    ``lambda(x) = (l0 - linf) exp(-(l0' / (l0 - linf)) x) + linf``

    with ``l0 = gain_at_zero`` (the gain as ``x -> 0``), ``linf = gain_at_infinity`` (as
    ``x -> inf``) and ``l0' = slope_at_zero``; its slope at 0 is ``-l0'``. As ViSP's
    ``initStandard``, when ``|l0 - linf|`` is below the machine epsilon the exponent's rate is
    0 and the gain is the constant ``linf``. ``x >= 0`` is ``||J^+ e||_inf``
    (:func:`velocity_error_norm`).

    The gain stays between ``l0`` and ``linf`` when ``l0'`` has the sign of ``l0 - linf``;
    otherwise (e.g. ``l0 < linf`` with ``l0' > 0``) it runs away without bound, as ViSP's
    does (here to ``+-inf`` rather than an overflow error).
    """
    a = gain_at_zero - gain_at_infinity  # coeff_a
    b = 0.0 if abs(a) <= np.finfo(float).eps else slope_at_zero / a  # coeff_b
    try:
        decay = math.exp(-b * x)
    except OverflowError:
        decay = math.inf
    return a * decay + gain_at_infinity  # coeff_c = gain_at_infinity


def velocity_error_norm(x: np.ndarray) -> float:
    """``||x||_inf`` of the velocity-space error ``x = J^+ e`` [m, rad]: the argument ViSP's
    ``vpAdaptiveGain::operator()(const vpColVector &)`` gives ``value`` (``x.infinityNorm()``,
    with ``vpServo`` passing ``e1``)."""
    return float(np.max(np.abs(x)))


def continuous_start(
    gain: float, x: np.ndarray, x_initial: np.ndarray, t: float, mu: float
) -> np.ndarray:
    """ViSP's continuous sequencing (``vpServo::computeControlLaw(double t)``), written as
    ViSP writes it, in this course's sign: ``u = gain x - gain x(0) exp(-mu t)``.

    ``gain`` [1/s] is ``lambda(x)`` of the current ``x = J^+ e`` (not of ``x(0)``);
    ``x_initial`` is ``x`` at the run's first command; ``t`` [s] the time of this command
    since the start (``k T`` at the k-th sample); ``mu`` [1/s]. At ``t = 0`` the command is
    exactly zero, and as ``t`` grows it tends to the plain law ``gain x``: the velocity starts
    from rest instead of jumping to ``gain x(0)``.
    """
    return gain * x - gain * x_initial * math.exp(-mu * t)  # ViSP: -l e1 + l e1(0) exp(-mu t)
