"""Speed measurements, run by ``vservo bench`` (never timed asserts in tests).

A benchmark module gives ``run(quick) -> dict`` and ``print_table(figures)``; :func:`main`
runs one on its own (``python -m benchmarks.NAME [--quick] [--json]``)."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable


def main(module: str, doc: str | None, run: Callable[..., dict], print_table: Callable,
         argv: list[str] | None = None) -> int:  # fmt: skip
    """``python -m benchmarks.<module> [--quick] [--json]``: its figures as a table or JSON."""
    parser = argparse.ArgumentParser(prog=f"python -m {module}", description=doc)
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (noisier)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    figures = run(quick=args.quick)
    if args.json:
        print(json.dumps(figures))
    else:
        print_table(figures)
    return 0
