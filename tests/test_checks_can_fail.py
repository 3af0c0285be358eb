"""The README's promise, held: every check of every lesson has a test (in
tests/test_check_failures_*.py) that feeds it a broken input and asserts that it FAILS."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

from app.course.lesson import Lesson, all_lessons

HERE = Path(__file__).parent


def _failure_tests() -> set[tuple[str, str]]:
    """``(lesson id, check name)`` of every ``check_fails(LESSON, "name", ...)`` call."""
    found = set()
    for path in sorted(HERE.glob("test_check_failures_*.py")):
        module = importlib.import_module(f"tests.{path.stem}")
        for node in ast.walk(ast.parse(path.read_text())):
            is_call = isinstance(node, ast.Call) and getattr(node.func, "id", "") == "check_fails"
            if not is_call or len(node.args) < 2:
                continue
            target, name = node.args[0], node.args[1]
            lesson = eval(compile(ast.Expression(target), str(path), "eval"), vars(module))
            assert isinstance(lesson, Lesson) and isinstance(name, ast.Constant), ast.dump(node)
            found.add((lesson.id, name.value))
    return found


def test_every_check_has_a_failure_test() -> None:
    tested = _failure_tests()
    missing = [
        f"{lesson.id}/{check.name}"
        for lesson in all_lessons().values()
        for check in lesson.checks
        if (lesson.id, check.name) not in tested
    ]
    assert not missing, f"checks with no test that makes them fail: {missing}"
