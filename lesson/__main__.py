"""`python -m lesson ...`: see lesson.cli."""

from .cli import main

raise SystemExit(main())
