"""What a lesson is: a declaration in data, from which the CLI, the checks and the UI are made.

A lesson module in ``lessons/`` defines ``LESSON = Lesson(...)`` with

* ``id``, ``section``, ``title``, ``summary``;
* ``equations``: LaTeX with the tutorial's equation numbers;
* ``params``: typed :class:`Param` s (these become sliders, dropdowns, pose fields and the
  CLI's ``--set`` keys); ``live`` ones act on the running loop, the others reset the run;
* ``steps``: the guided :class:`Step` s (markdown, a "try this", and a condition on the
  running loop that marks the step done);
* ``build(params) -> ServoLoop`` and ``configure(loop, params)`` (applies the live params);
* ``checks``: the claims the lesson teaches, as :class:`Check` s run headless.
"""

from __future__ import annotations

import dataclasses
import difflib
import importlib
import pkgutil
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app import geometry as geo

__all__ = [
    "Check",
    "CheckResult",
    "Equation",
    "Lesson",
    "Param",
    "ParamError",
    "Step",
    "UnknownLesson",
    "all_lessons",
    "borrow_param",
    "find_param",
    "get_lesson",
    "resolve_params",
]

KINDS = ("float", "int", "choice", "bool", "pose")


def _article(kind: str) -> str:
    return f"an {kind}" if kind[0] in "aeiou" else f"a {kind}"


class ParamError(ValueError):
    """A parameter value or name that cannot be used; the message is for the user."""


@dataclass(frozen=True)
class Param:
    """One typed parameter of a lesson.

    ``kind`` is float | int | choice | bool | pose. Numbers have ``low``/``high`` (inclusive)
    and ``step``; choices have ``choices``; a pose is the string ``"x,y,z,rx,ry,rz"``
    (m, deg, ``R = Rx Ry Rz``). ``live``: a change acts on the running loop at its next tick;
    otherwise it defines the start and resets the run.
    """

    name: str
    kind: str
    default: Any
    help: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    step: float | None = None
    choices: tuple[str, ...] = ()
    live: bool = True
    group: str = ""  # inputs with the same group sit together in the browser (a folder)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"parameter {self.name}: kind must be one of {KINDS}")
        if self.kind in ("float", "int") and None in (self.low, self.high, self.step):
            raise ValueError(f"parameter {self.name}: a number needs low, high and step")
        if self.kind == "choice" and not self.choices:
            raise ValueError(f"parameter {self.name}: a choice needs its choices")
        self.validate(self.default)

    def describe_range(self) -> str:
        if self.kind == "choice":
            return "one of " + " | ".join(self.choices)
        if self.kind == "bool":
            return "true | false"
        if self.kind == "pose":
            return "'x,y,z,rx,ry,rz' (m, deg)"
        unit = f" {self.unit}" if self.unit else ""
        return f"{self.low:g} to {self.high:g}{unit}"

    def parse(self, text: str) -> Any:
        """A value from command-line text; :class:`ParamError` says what is expected."""
        text = str(text).strip()
        try:
            if self.kind == "float":
                value: Any = float(text)
            elif self.kind == "int":
                value = int(text)
            elif self.kind == "bool":
                low = text.lower()
                if low not in ("true", "false", "1", "0", "yes", "no", "on", "off"):
                    raise ValueError
                value = low in ("true", "1", "yes", "on")
            else:
                value = text
        except ValueError:
            raise ParamError(
                f"{self.name}={text!r}: expected {_article(self.kind)}, {self.describe_range()}"
            ) from None
        return self.validate(value)

    def validate(self, value: Any) -> Any:
        """The value, checked (and normalised) for this parameter."""
        if self.kind in ("float", "int"):
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
                raise ParamError(f"{self.name}: expected {_article(self.kind)}, got {value!r}")
            if self.kind == "int" and float(value) != int(value):
                raise ParamError(f"{self.name}: expected a whole number, got {value!r}")
            value = int(value) if self.kind == "int" else float(value)
            if not np.isfinite(value) or not (self.low <= value <= self.high):
                raise ParamError(f"{self.name}={value:g} is out of range: {self.describe_range()}")
            return value
        if self.kind == "choice":
            if value not in self.choices:
                raise ParamError(f"{self.name}={value!r}: expected {self.describe_range()}")
            return value
        if self.kind == "bool":
            if not isinstance(value, (bool, np.bool_)):
                raise ParamError(f"{self.name}: expected true or false, got {value!r}")
            return bool(value)
        try:
            geo.parse_pose(value)
        except ValueError as err:
            raise ParamError(f"{self.name}={value!r}: {err}") from None
        return str(value)


def find_param(params: tuple[Param, ...], name: str, owner: str) -> Param:
    """The parameter called ``name`` among ``params`` (``owner``'s, for the message); a
    :class:`ParamError` naming the close ones if there is none."""
    for p in params:
        if p.name == name:
            return p
    names = [p.name for p in params]
    close = difflib.get_close_matches(name, names, n=3)
    hint = f" (did you mean {', '.join(close)}?)" if close else ""
    raise ParamError(f"{owner} has no parameter {name!r}{hint}; valid: {', '.join(names)}")


def resolve_params(
    params: tuple[Param, ...],
    owner: str,
    values: Mapping[str, Any] | None = None,
    texts: Mapping[str, str] | None = None,
) -> dict[str, Any]:
    """Every parameter's value, in the table's order: its default, overridden by ``values``
    (validated) and by parsed ``texts``."""
    out = {p.name: p.default for p in params}
    for name, value in (values or {}).items():
        out[name] = find_param(params, name, owner).validate(value)
    for name, text in (texts or {}).items():
        out[name] = find_param(params, name, owner).parse(text)
    return out


def borrow_param(params: tuple[Param, ...], name: str, **changes: Any) -> Param:
    """The parameter called ``name`` (same range, unit and meaning), with ``changes``: how a
    table that is not a lesson's (a run two lessons build) lends a parameter to another."""
    return dataclasses.replace(find_param(params, name, "the table"), **changes)


@dataclass(frozen=True)
class Equation:
    """An equation of the tutorial: its number there, LaTeX, and what it says."""

    number: str
    latex: str
    caption: str = ""


@dataclass(frozen=True)
class Step:
    """A guided step: markdown text, something to try, and when it counts as done.

    ``done(loop, params)`` is evaluated on the running loop; None means "read and go on".
    """

    title: str
    text: str
    try_this: str = ""
    done: Callable[[Any, Mapping[str, Any]], bool] | None = None


@dataclass
class CheckResult:
    ok: bool
    detail: str


@dataclass(frozen=True)
class Check:
    """A claim of the lesson, proved on headless runs; ``run()`` returns a CheckResult."""

    name: str
    claim: str
    run: Callable[[], CheckResult]


@dataclass(frozen=True)
class Lesson:
    id: str
    section: str
    title: str
    summary: str
    equations: tuple[Equation, ...]
    params: tuple[Param, ...]
    steps: tuple[Step, ...]
    build: Callable[[Mapping[str, Any]], Any]
    configure: Callable[[Any, Mapping[str, Any]], None]
    checks: tuple[Check, ...] = field(default=())
    # Where the browser's 3D viewer starts: ((x, y, z) of the eye, (x, y, z) looked at) [m].
    viewpoint: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None

    def param(self, name: str) -> Param:
        return find_param(self.params, name, self.id)

    def defaults(self) -> dict[str, Any]:
        return {p.name: p.default for p in self.params}

    def resolve(
        self, values: Mapping[str, Any] | None = None, texts: Mapping[str, str] | None = None
    ) -> dict[str, Any]:
        """All parameter values: defaults, overridden by ``values`` and by parsed ``texts``."""
        return resolve_params(self.params, self.id, values, texts)

    def run(self, values: Mapping[str, Any] | None = None, **overrides: Any):
        """Build and run headless; the :class:`~app.trace.Trace`."""
        params = self.resolve({**(values or {}), **overrides})
        return self.build(params).run()


class UnknownLesson(LookupError):
    """An id that is not in the catalogue; the message suggests close ones."""


def all_lessons() -> dict[str, Lesson]:
    """Every lesson declared in the ``lessons`` package, by id, in catalogue order."""
    import lessons

    found: dict[str, Lesson] = {}
    for info in sorted(pkgutil.iter_modules(lessons.__path__), key=lambda i: i.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"lessons.{info.name}")
        lesson = getattr(module, "LESSON", None)
        if isinstance(lesson, Lesson):
            if lesson.id in found:
                raise RuntimeError(f"two lessons declare the id {lesson.id!r}")
            found[lesson.id] = lesson
    return dict(sorted(found.items(), key=lambda kv: _catalogue_key(kv[0])))


def _catalogue_key(lesson_id: str) -> tuple:
    """Lessons sort by the id's head (its section, "4a" before "10a"); within one head the
    sort is stable, so module-file order decides (s4a1_... before s4a2_...)."""
    head = lesson_id.split("-", 1)[0]
    digits = "".join(c for c in head if c.isdigit())
    return (int(digits or 0), head)


def get_lesson(lesson_id: str) -> Lesson:
    lessons_by_id = all_lessons()
    if lesson_id in lessons_by_id:
        return lessons_by_id[lesson_id]
    close = difflib.get_close_matches(lesson_id, list(lessons_by_id), n=3, cutoff=0.4)
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    raise UnknownLesson(f"no lesson {lesson_id!r}{hint} (`vservo lessons` lists them)")
