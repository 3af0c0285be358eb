"""Shared test helpers."""

from __future__ import annotations

import pytest


def _follow(lesson, index: int, change: dict, samples: int) -> None:
    """A guided step is not done at the defaults, and is done after its "Try this": the
    ``change`` of parameters, then up to ``samples`` samples of play."""
    step = lesson.steps[index]
    defaults = lesson.defaults()
    assert not step.done(lesson.build(defaults), defaults), "done before the student acts"
    params = lesson.resolve({**defaults, **change})
    loop = lesson.build(params)
    for _ in range(samples):
        if not loop.step():
            break
    assert step.done(loop, params), f"not done after {loop.k} samples: {loop.stop_reason}"


@pytest.fixture
def follow_try_this():
    """``follow_try_this(LESSON, index, change, samples)``: see :func:`_follow`."""
    return _follow
