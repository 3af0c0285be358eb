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
from typing import Any, Protocol, runtime_checkable

import numpy as np

from app.core import geometry as geo
from app.core.choice import Choice

__all__ = [
    "Check",
    "CheckResult",
    "Choice",
    "Claim",
    "Equation",
    "Lesson",
    "LessonLoop",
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


@dataclass(frozen=True, kw_only=True)
class Param:
    """One typed parameter of a lesson, declared by keyword: :meth:`float`, :meth:`int`,
    :meth:`choice`, :meth:`bool` or :meth:`pose` (the constructor takes keywords only).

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
    choices: tuple[str, ...] | type[Choice] = ()
    live: bool = True
    group: str = ""  # inputs with the same group sit together in the browser (a folder)

    # --- the declarations, by keyword -------------------------------------------------------
    @classmethod
    def float(
        cls,
        name: str,
        default,
        *,
        low,
        high,
        step,
        help: str,
        unit: str = "",
        live: bool = True,
        group: str = "",
    ) -> Param:
        """A real number in ``[low, high]`` on a grid of ``step`` (a slider)."""
        return cls(name=name, kind="float", default=default, help=help, unit=unit, low=low,
                   high=high, step=step, live=live, group=group)  # fmt: skip

    @classmethod
    def int(
        cls,
        name: str,
        default,
        *,
        low,
        high,
        step=1,
        help: str,
        unit: str = "",
        live: bool = True,
        group: str = "",
    ) -> Param:
        """A whole number in ``[low, high]``."""
        return cls(name=name, kind="int", default=default, help=help, unit=unit, low=low,
                   high=high, step=step, live=live, group=group)  # fmt: skip

    @classmethod
    def choice(
        cls, name: str, default: Choice, *, help: str, live: bool = True, group: str = ""
    ) -> Param:
        """One member of ``type(default)``, a :class:`Choice` enum (a dropdown of labels)."""
        if not isinstance(default, Choice):
            raise TypeError(f"parameter {name}: the default of a choice is a Choice member")
        return cls(name=name, kind="choice", default=default, help=help, choices=type(default),
                   live=live, group=group)  # fmt: skip

    @classmethod
    def bool(
        cls, name: str, default: bool, *, help: str, live: bool = True, group: str = ""
    ) -> Param:
        """True or false (a checkbox)."""
        return cls(name=name, kind="bool", default=default, help=help, live=live, group=group)

    @classmethod
    def pose(
        cls, name: str, default: str, *, help: str, live: bool = True, group: str = ""
    ) -> Param:
        """A pose ``"x,y,z,rx,ry,rz"`` (m, deg, ``R = Rx Ry Rz``; a text field)."""
        return cls(name=name, kind="pose", default=default, help=help, live=live, group=group)

    @property
    def choice_type(self) -> type[Choice] | None:
        """The :class:`Choice` enum of a choice declared with one (else None)."""
        c = self.choices
        return c if isinstance(c, type) and issubclass(c, Choice) else None

    @property
    def choice_values(self) -> tuple[str, ...]:
        """The choices' keys, in order."""
        enum = self.choice_type
        return tuple(m.value for m in enum) if enum else tuple(self.choices)

    def choice_label(self, value: Any) -> str:
        """What the browser shows for a choice's value."""
        enum = self.choice_type
        return enum(value).label if enum else str(value)

    def choice_from_label(self, label: str) -> Any:
        """The value whose label (or key) is ``label``; :class:`ParamError` if none."""
        enum = self.choice_type
        if enum:
            for member in enum:
                if label in (member.label, member.value):
                    return member
        elif label in self.choices:
            return label
        raise ParamError(f"{self.name}={label!r}: expected {self.describe_range()}")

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
            return "one of " + " | ".join(self.choice_values)
        if self.kind == "bool":
            return "true | false"
        if self.kind == "pose":
            return "'x,y,z,rx,ry,rz' (m, deg)"
        unit = f" {self.unit}" if self.unit else ""
        if self.kind == "int":
            return f"{int(self.low)} to {int(self.high)}{unit}"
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
            enum = self.choice_type
            if enum is not None and value not in self.choice_values:
                # a label the browser shows is taken for its key ("calibrated (2e)")
                value = next((m for m in enum if value == m.label), value)
            if value not in self.choice_values:
                raise ParamError(f"{self.name}={value!r}: expected {self.describe_range()}")
            return enum(value) if enum else value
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
    ``setup``: the parameter values the step's text assumes, on top of the lesson's defaults
    (None: whatever the student has set; ``{}``: the defaults). The guide offers to apply
    them ("Set up this step": the values, then a new run) and says when the settings in force
    differ from them. ``tries``: the parameter values the "try this" asks the student to set,
    on top of the set-up (``{}``: it asks for none, only to read, press Play or watch; None:
    not declared). Set-up, then tries, then running the loop is what ticks the step (a test
    walks every lesson that way); the tried parameters are not differences from the set-up.
    """

    title: str
    text: str
    try_this: str = ""
    done: Callable[[Any, Mapping[str, Any]], bool] | None = None
    setup: Mapping[str, Any] | None = None
    tries: Mapping[str, Any] | None = None

    def differences(self, lesson: Lesson, params: Mapping[str, Any]) -> dict[str, Any]:
        """The parameters whose values in ``params`` are not this step's set-up, with the
        set-up's value (empty without a set-up); those the try-this sets do not count."""
        if self.setup is None:
            return {}
        wanted = lesson.resolve(self.setup)
        tried = set(self.tries or ())
        return {
            name: value
            for name, value in wanted.items()
            if name not in tried and params.get(name) != value
        }

    def tried(self, lesson: Lesson) -> dict[str, Any]:
        """Every parameter's value once the set-up and then the try-this are applied."""
        return lesson.resolve({**(self.setup or {}), **(self.tries or {})})


@dataclass(frozen=True)
class Claim:
    """One sub-claim of a check: the figure measured, the bound it must meet, and whether it
    does. Made by :meth:`below`, :meth:`above`, :meth:`equal`, :meth:`within` or :meth:`holds`
    so that the bound is written once, where it is tested."""

    name: str
    figure: Any  # what was measured (a number, a count, a truth value)
    bound: str  # what it must be, e.g. "< 1e-09" or "== 191"
    ok: bool

    @classmethod
    def below(cls, name: str, figure, bound) -> Claim:
        return cls(name, figure, f"< {bound:g}", bool(figure < bound))

    @classmethod
    def above(cls, name: str, figure, bound) -> Claim:
        return cls(name, figure, f"> {bound:g}", bool(figure > bound))

    @classmethod
    def at_most(cls, name: str, figure, bound) -> Claim:
        return cls(name, figure, f"<= {bound:g}", bool(figure <= bound))

    @classmethod
    def at_least(cls, name: str, figure, bound) -> Claim:
        return cls(name, figure, f">= {bound:g}", bool(figure >= bound))

    @classmethod
    def equal(cls, name: str, figure, expected) -> Claim:
        return cls(name, figure, f"== {expected!r}", bool(figure == expected))

    @classmethod
    def within(cls, name: str, figure, target, tolerance) -> Claim:
        """``|figure - target| <= tolerance``."""
        return cls(
            name, figure, f"{target:g} +/- {tolerance:g}", bool(abs(figure - target) <= tolerance)
        )

    @classmethod
    def holds(cls, name: str, condition, figure: Any = None) -> Claim:
        """A truth (``figure``: what it was judged on, when there is one number to show)."""
        return cls(name, bool(condition) if figure is None else figure, "true", bool(condition))

    def describe(self) -> str:
        """One line: name, figure and bound, e.g. ``dpose: 2.1e-13 (< 1e-09)``."""
        fig = self.figure
        shown = f"{fig:.3g}" if isinstance(fig, float) else str(fig)
        return f"{self.name}: {shown} ({self.bound})"


@dataclass
class CheckResult:
    """The outcome of a check: ``ok``, one line of ``detail`` with its figures (what
    ``vservo check`` prints), and the named sub-claims it is made of (:meth:`of`)."""

    ok: bool
    detail: str
    claims: tuple[Claim, ...] = ()

    @classmethod
    def of(cls, detail: str, *claims: Claim) -> CheckResult:
        """A result made of ``claims``: ok when every one holds."""
        if not claims:
            raise ValueError("a check result needs at least one claim")
        return cls(all(c.ok for c in claims), detail, tuple(claims))

    @property
    def failed(self) -> tuple[Claim, ...]:
        """The sub-claims that do not hold."""
        return tuple(c for c in self.claims if not c.ok)


@dataclass(frozen=True)
class Check:
    """A claim of the lesson, proved on headless runs; ``run()`` returns a CheckResult."""

    name: str
    claim: str
    run: Callable[[], CheckResult]


@runtime_checkable
class LessonLoop(Protocol):
    """What every loop a lesson builds is, whatever its stages: the runner, the UI, the CLI
    and the tests drive it through this face only (a test holds every lesson to it).

    The state: ``k`` samples taken, ``t`` [s] of the next one, ``settings.period`` [s],
    ``stop_reason`` (None while the run goes on), ``stopped``, ``converged``.
    """

    k: int
    stop_reason: str | None

    @property
    def t(self) -> float: ...

    @property
    def stopped(self) -> bool: ...

    @property
    def converged(self) -> bool: ...

    def step(self) -> bool:
        """Take one sample (or move the scene one period); False once stopped."""

    def reset(self) -> None:
        """Back to the start of the run, with the parameters in force."""

    def trace(self) -> Any:
        """The record so far, as one :class:`~app.sim.trace.Trace`."""

    def metrics(self) -> dict:
        """What the run achieved so far (what ``vservo run`` prints)."""

    def view(self) -> Any:
        """What the browser shows now, an :class:`~app.course.view.View`."""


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

    def start(self, params: Mapping[str, Any]) -> LessonLoop:
        """The run of resolved parameter values ``params``, ready to step: ``build(params)``,
        whose ``reset()`` builds it again from the same start, and whose record names this
        lesson."""
        params = dict(params)
        loop = self.build(params)
        loop.restart = lambda: self.start(params)
        meta = getattr(loop, "meta", None)
        if isinstance(meta, dict):
            meta.setdefault("lesson", self.id)
        return loop

    def run(self, values: Mapping[str, Any] | None = None, **overrides: Any):
        """Build and run headless; what the loop's ``run()`` returns (a servo loop's
        :class:`~app.sim.trace.Trace`, a scene the loop itself: its ``trace()`` then)."""
        params = self.resolve({**(values or {}), **overrides})
        return self.start(params).run()


class UnknownLesson(LookupError):
    """An id that is not in the catalogue; the message suggests close ones."""


def all_lessons() -> dict[str, Lesson]:
    """Every lesson declared in the ``lessons`` package, by id, in catalogue order."""
    lessons = importlib.import_module("lessons")  # the plug-ins: found, not depended on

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
