"""A table of parameters that is not one lesson's own: a run that two lessons build.

A lesson resolves its parameters with :meth:`app.lesson.Lesson.resolve`; a run declared in
``app/`` (its :class:`~app.lesson.Param` tuple) is resolved here, the same way: the defaults,
overridden by the given values, each validated (and normalised) by its parameter; another
table may borrow a parameter from it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from app.lesson import Param


def param(params: tuple[Param, ...], name: str) -> Param:
    """The parameter called ``name`` (KeyError if there is none)."""
    for p in params:
        if p.name == name:
            return p
    raise KeyError(f"no parameter {name!r}; valid: {', '.join(p.name for p in params)}")


def borrow(params: tuple[Param, ...], name: str, **changes: Any) -> Param:
    """The parameter called ``name`` (same range, unit and meaning), with ``changes``."""
    return dataclasses.replace(param(params, name), **changes)


def resolve(params: tuple[Param, ...], values: Mapping[str, Any]) -> dict[str, Any]:
    """Every parameter's value: its default, overridden by ``values`` (validated)."""
    out = {p.name: p.default for p in params}
    for name, value in values.items():
        out[name] = param(params, name).validate(value)
    return out
