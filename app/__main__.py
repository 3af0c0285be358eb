"""``python -m app``: the same as the ``vservo`` command."""

from app.cli import main

if __name__ == "__main__":  # not when a worker process imports the main module
    raise SystemExit(main())
