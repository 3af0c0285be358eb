"""Headless Debian chromium for Playwright: the one recipe the tests, tools and benchmarks use.

Never a downloaded browser (``playwright install`` fails here): ``/usr/bin/chromium`` from
``apt-get install chromium``. Software WebGL (``--disable-gpu``) works but is slow; the
background-networking flags keep chromium from calling hosts this machine cannot reach.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["CHROMIUM", "CHROMIUM_ARGS", "launch"]

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = (
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)
VIEWPORT = {"width": 1600, "height": 1000}


def launch(playwright, profile_dir: str | Path, **options):
    """A persistent headless context in ``profile_dir`` (Playwright refuses --user-data-dir)."""
    options.setdefault("viewport", VIEWPORT)
    return playwright.chromium.launch_persistent_context(
        str(profile_dir),
        executable_path=str(CHROMIUM),
        headless=True,
        args=list(CHROMIUM_ARGS),
        **options,
    )
