"""ViSP's gain schedules (app/control/gain_schedule.py): the adaptive gain of vpAdaptiveGain and
the continuous start of vpServo::computeControlLaw(t), alone and in the resolved-rate law."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.control import gain_schedule as gs
from app.control.ibvs import IbvsSettings, ResolvedRateIbvs
from app.core import geometry as geo
from app.core.camera import Camera, Intrinsics
from app.core.fault import ServoFault
from app.world.scene import square_target

VISP = gs.VISP_TUTORIAL_GAIN  # (4, 0.4, 30)


@pytest.mark.parametrize("params", [VISP, (1.666, 0.1666, 1.666), (0.5, 2.0, -3.0)])
def test_adaptive_gain_ends_slope_and_monotony(params) -> None:
    l0, linf, slope = params
    assert gs.adaptive_gain(0.0, *params) == pytest.approx(l0, abs=1e-15)
    assert gs.adaptive_gain(1e6, *params) == pytest.approx(linf, abs=1e-15)
    h = 1e-7
    derivative = (gs.adaptive_gain(h, *params) - gs.adaptive_gain(0.0, *params)) / h
    assert derivative == pytest.approx(-slope, rel=1e-5)
    x = np.linspace(0.0, 2.0, 201)
    values = np.array([gs.adaptive_gain(v, *params) for v in x])
    steps = np.diff(values)
    assert np.all(steps < 0) if l0 > linf else np.all(steps > 0)  # monotone toward linf
    assert np.all((values - linf) * (l0 - linf) >= 0)  # never beyond its two ends


def test_adaptive_gain_is_vispS_formula() -> None:
    """lambda(x) = (l0 - linf) exp(-(l0' / (l0 - linf)) x) + linf, at a few points."""
    for x in (0.0, 0.01, 0.1, 0.37):
        expected = 3.6 * math.exp(-(30.0 / 3.6) * x) + 0.4
        assert gs.adaptive_gain(x, *VISP) == pytest.approx(expected, rel=1e-15)


def test_a_runaway_schedule_stops_the_run_with_its_reason() -> None:
    """l0 < linf with l0' > 0: ViSP's lambda falls without bound; the law says so."""
    assert gs.adaptive_gain(1e3, 0.2, 0.4, 30.0) == -math.inf
    law, views = _law_and_views(
        gain_schedule=gs.GainSchedule.ADAPTIVE, gain_at_zero=0.2, gain_at_infinity=0.4
    )
    with pytest.raises(ServoFault, match="falls without bound"):
        law.command(views[0].px, views[0].depth)


def test_equal_ends_give_a_constant_gain_as_visp() -> None:
    """initStandard: |l0 - linf| <= eps sets the rate to 0, and lambda = linf everywhere."""
    assert all(gs.adaptive_gain(x, 0.7, 0.7, 30.0) == 0.7 for x in (0.0, 1.0, 1e9))


def test_velocity_error_norm_is_the_infinity_norm() -> None:
    assert gs.velocity_error_norm(np.array([0.1, -0.3, 0.2, 0.0, 0.05, -0.01])) == 0.3


def test_continuous_start_is_zero_at_t0_and_tends_to_the_plain_law() -> None:
    rng = np.random.default_rng(3)
    x0, x = rng.normal(size=6), rng.normal(size=6)
    assert np.array_equal(gs.continuous_start(1.3, x0, x0, 0.0, 4.0), np.zeros(6))
    gaps = [
        np.abs(gs.continuous_start(1.3, x, x0, t, 4.0) - 1.3 * x).max() for t in (0.0, 0.5, 2, 10)
    ]
    assert np.all(np.diff(gaps) < 0) and gaps[-1] < 1e-15
    np.testing.assert_allclose(  # the gap is K x(0) exp(-mu t)
        gs.continuous_start(1.3, x, x0, 0.5, 4.0), 1.3 * x - 1.3 * x0 * math.exp(-2.0), rtol=1e-15
    )


# --- in the law ------------------------------------------------------------------------


def _law_and_views(**settings):
    """A law taught at the goal 0.75 m in front, and two camera views of the target."""
    camera = Camera(Intrinsics())
    points = square_target(0.2)
    goal = camera.project(geo.transform_points(geo.parse_pose("0,0,0.75,0,0,0"), points))
    law = ResolvedRateIbvs(goal.px, goal.depth, camera.intrinsics, IbvsSettings(**settings))
    views = [
        camera.project(geo.transform_points(geo.parse_pose(pose), points))
        for pose in ("0.1,-0.05,0.9,5,-5,30", "0.05,0,0.8,2,-2,10")
    ]
    return law, views


def test_the_law_takes_the_gain_of_j_plus_e() -> None:
    plain, views = _law_and_views(gain=1.0)
    adaptive, _ = _law_and_views(gain_schedule=gs.GainSchedule.ADAPTIVE)
    x = plain.command(views[0].px, views[0].depth)  # J+ e
    u = adaptive.command(views[0].px, views[0].depth)
    gain = gs.adaptive_gain(np.abs(x).max(), *VISP)
    np.testing.assert_allclose(u, gain * x, rtol=1e-15)
    assert adaptive.gain_used == gain


def test_the_continuous_start_starts_at_rest_and_tends_to_the_plain_law() -> None:
    mu, T = 4.0, 0.04
    plain, views = _law_and_views(gain_schedule=gs.GainSchedule.ADAPTIVE)
    smooth, _ = _law_and_views(gain_schedule=gs.GainSchedule.ADAPTIVE, continuous_start_mu=mu)
    assert np.array_equal(smooth.command(views[0].px, views[0].depth), np.zeros(6))
    x0 = smooth.x_initial.copy()
    gaps = []
    for k in range(1, 200):  # the same view each sample: only t = k T moves
        u = smooth.command(views[1].px, views[1].depth)
        gaps.append(np.abs(u - plain.command(views[1].px, views[1].depth)).max())
        if k == 5:
            gain = plain.gain_used  # lambda of the current J+ e, not of x(0)
            np.testing.assert_allclose(
                u, plain.command(views[1].px, views[1].depth) - gain * x0 * math.exp(-mu * k * T)
            )
    assert np.all(np.diff(gaps) <= 0) and gaps[-1] < 1e-12
    assert smooth.samples == 200 and np.array_equal(smooth.x_initial, x0)


def test_a_live_settings_change_keeps_the_start() -> None:
    """configure replaces the settings between two samples: x(0) and the count stay."""
    law, views = _law_and_views(continuous_start_mu=4.0)
    law.command(views[0].px, views[0].depth)
    x0 = law.x_initial
    law.settings = IbvsSettings(gain=2.0, continuous_start_mu=4.0)
    law.set_intrinsics(law.intrinsics)
    law.command(views[1].px, views[1].depth)
    assert law.x_initial is x0 and law.samples == 2


def test_settings_refuse_an_unknown_schedule_and_a_negative_mu() -> None:
    with pytest.raises(ValueError, match="gain_schedule"):
        IbvsSettings(gain_schedule="exponential")
    with pytest.raises(ValueError, match="continuous_start_mu"):
        IbvsSettings(continuous_start_mu=-1.0)
