"""``python -m app``: the same as the ``vservo`` command."""

from app.cli import main

raise SystemExit(main())
