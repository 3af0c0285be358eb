"""Lesson 7-dynamics: the latency budget, the loop model the readout shows, the view, the two
plants, and a live gain change acting on the running loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.control.discrete_loop import stability_bound
from app.course.lesson import ParamError, get_lesson
from app.course.runs.dynamics import Plant, latency_budget, loop_model
from app.sim.architectures import ArchitectureRun

LESSON = get_lesson("7-dynamics")


def test_the_latency_parts_add_up_to_the_delay_in_samples() -> None:
    p = LESSON.resolve({"integration_ms": 20.0, "transport_ms": 40.0, "computation_ms": 5.0,
                        "link_ms": 3.0, "period": 0.04})  # fmt: skip
    total, delay = latency_budget(p)
    assert total == 68.0 and delay == pytest.approx(1.7)
    model = loop_model(p)
    assert (model.whole, model.fraction) == (1, pytest.approx(0.7))
    assert model.poles.size == 3  # z^3 - z^2 + g (1 - f) z + g f


def test_the_model_is_the_papers_bound_and_fastest_gain() -> None:
    p = LESSON.resolve({"transport_ms": 80.0, "gain": 3.7})
    m = loop_model(p)
    assert m.bound_per_sample == pytest.approx(2 * math.sin(math.pi / 10))
    assert m.fastest_per_sample == pytest.approx(4 / 27)
    assert m.radius == pytest.approx(0.679, abs=1e-3) and m.stable  # 3.7 for 3.7037: a V
    assert not loop_model({**p, "gain": 16.0}).stable


def test_the_run_decays_at_the_models_rate_and_a_live_gain_change_acts() -> None:
    loop = LESSON.start(LESSON.resolve({"transport_ms": 40.0, "gain": 10.0}))  # d = 1, K T 0.4
    for _ in range(60):
        assert loop.step()
    e = np.asarray(loop.recorder.rows["error_norm"])
    rho = loop_model(loop.recorder.meta["params"]).radius
    assert e[59] / e[39] == pytest.approx(rho**20, rel=0.05)
    LESSON.configure(loop, LESSON.resolve({"transport_ms": 40.0, "gain": 30.0}))  # K T 1.2 > 1
    for _ in range(60):
        if not loop.step():
            break
    e = np.asarray(loop.recorder.rows["error_norm"])
    assert e[-1] > e[59], "past the bound the error grows"


def test_the_view_shows_the_z_plane_on_a_screen_and_the_readout() -> None:
    loop = LESSON.start(LESSON.resolve({"computation_ms": 10.0, "gain": 75.0}))
    for _ in range(50):
        loop.step()
    view = loop.view()
    (image,) = view.images
    assert image.image_rgb.shape == (480, 480, 3) and image.image_rgb.dtype == np.uint8
    assert [p.name for p in view.planes] == ["z-plane"]
    assert view.plots[0].log_y and len(view.plots[0].x) == 50
    for text in ("D = 0.250", "f = 0.250", "K T = 3.0000", "K T < 4.0000", "ρ = 0.8660"):
        assert text in view.readout, text
    unstable = LESSON.start(LESSON.resolve({"gain": 60.0}))  # K T = 2.4: the pole at -1.4
    red = np.array([220, 40, 40])
    assert np.any(np.all(unstable.view().images[0].image_rgb == red, axis=-1))


def test_the_joint_servo_plant_and_its_bound() -> None:
    p = LESSON.resolve({"plant": Plant.JOINT_SERVO, "gain": 60.0})
    loop = LESSON.start(p)
    assert isinstance(loop, ArchitectureRun)
    for _ in range(30):
        assert loop.step()
    model = loop_model(p)
    assert model.joint_bound_per_sample / stability_bound(0) - 1 == pytest.approx(0.3745, abs=1e-3)
    assert "Bound with the joint servo" in loop.view().readout
    with pytest.raises(ParamError, match="whole number of joint periods"):
        LESSON.build(LESSON.resolve({"plant": Plant.JOINT_SERVO, "joint_period_ms": 3.0}))
