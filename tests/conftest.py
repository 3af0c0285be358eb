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


def _check_fails(lesson, check_name: str, *claims: str):
    """Run ``lesson``'s check ``check_name`` (with whatever the test has broken) and assert it
    FAILS, and that each sub-claim named in ``claims`` is among those not met; the result."""
    check = next((c for c in lesson.checks if c.name == check_name), None)
    assert check is not None, f"{lesson.id} has no check {check_name!r}"
    result = check.run()
    assert not result.ok, f"{lesson.id}/{check_name} passed on a broken input: {result.detail}"
    failed = {c.name for c in result.failed}
    for name in claims:
        assert name in failed, (
            f"{lesson.id}/{check_name}: expected sub-claim {name!r} to fail; "
            f"failed: {sorted(failed)}; all: {[c.describe() for c in result.claims]}"
        )
    return result


@pytest.fixture
def check_fails():
    """``check_fails(LESSON, "check-name", "sub-claim", ...)``: see :func:`_check_fails`."""
    return _check_fails
