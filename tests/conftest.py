"""Shared test helpers."""

from __future__ import annotations

import pytest


def _follow(lesson, index: int, change: dict, samples: int):
    """Whether guided step ``index`` is done at the defaults before any play, whether it is done
    after its "Try this" (the ``change`` of parameters, then up to ``samples`` samples of
    play), and the loop played: ``(done_before, done_after, loop)``."""
    step = lesson.steps[index]
    defaults = lesson.defaults()
    before = step.done(lesson.build(defaults), defaults)
    params = lesson.resolve({**defaults, **change})
    loop = lesson.build(params)
    for _ in range(samples):
        if not loop.step():
            break
    return before, step.done(loop, params), loop


@pytest.fixture
def follow_try_this():
    """``follow_try_this(LESSON, index, change, samples)``: see :func:`_follow`."""
    return _follow
