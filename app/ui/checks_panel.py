"""The Checks tab: the lesson's claims, run on demand in the browser with their figures.

The checks run in a thread of their own (they take from a few milliseconds to a few
seconds), never in a GUI callback or the runner's thread; the tab says what runs, then each
check's PASS or FAIL, its claim, its figures and, for a failure, the sub-claims not met.
"""

from __future__ import annotations

import contextlib
import threading
import time

from app.course.lesson import Lesson
from app.ui.text import escape

__all__ = ["ChecksPanel", "check_markdown"]

RUN = "Run the checks"


def check_markdown(name: str, claim: str, ok: bool, detail: str, failed=(), seconds=0.0) -> str:
    """One check as the tab shows it (every text escaped: a detail is computed text)."""
    mark = "✓ PASS" if ok else "✗ FAIL"
    lines = [f"**{mark}** · {escape(name)} ({seconds:.2f} s): {escape(claim)}", escape(detail)]
    lines += [f"- not met: {escape(c.describe())}" for c in failed]
    return "\n\n".join(lines)


class ChecksPanel:
    """A button and the results of ``lesson``'s checks, inside the current GUI container."""

    def __init__(self, gui, lesson: Lesson):
        self.lesson = lesson
        self.button = gui.add_button(
            RUN, hint="run this lesson's checks headless: the claims it proves, with figures"
        )
        self.results = gui.add_markdown(
            f"{len(lesson.checks)} checks: what this lesson proves, each on headless runs."
        )
        self.button.on_click(lambda _event: self.start())
        self.handles = (self.button, self.results)
        self._thread: threading.Thread | None = None
        self.done = threading.Event()  # set when a run of the checks has finished (tests)

    def start(self) -> None:
        """Run every check in a background thread (a second click while they run: ignored)."""
        if self._thread is not None and self._thread.is_alive():
            return
        self.done.clear()
        self.button.disabled = True
        self._thread = threading.Thread(target=self._run, name="vservo-checks", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        parts: list[str] = []
        try:
            for i, check in enumerate(self.lesson.checks):
                self.results.content = "\n\n---\n\n".join(
                    [*parts, f"*running {escape(check.name)} ({i + 1} of "
                     f"{len(self.lesson.checks)})…*"]
                )  # fmt: skip
                t0 = time.perf_counter()
                try:
                    result = check.run()
                    ok, detail, failed = result.ok, result.detail, result.failed
                except Exception as err:  # a crashing check is a failed check, with its reason
                    ok, detail, failed = False, f"raised {type(err).__name__}: {err}", ()
                seconds = time.perf_counter() - t0
                parts.append(check_markdown(check.name, check.claim, ok, detail, failed, seconds))
            passed = sum("✓ PASS" in part for part in parts)
            summary = f"**{passed} of {len(parts)} checks pass.**"
            self.results.content = "\n\n---\n\n".join([summary, *parts])
        except Exception:  # the tab closed mid-run: nothing to show it on
            pass
        finally:
            with contextlib.suppress(Exception):  # the tab may be gone
                self.button.disabled = False
            self.done.set()

    def remove(self) -> None:
        for handle in self.handles:
            handle.remove()
