"""`python -m lesson ...`: see lesson.cli."""

import sys

try:
    from .cli import main

    status = main()
except KeyboardInterrupt:  # Ctrl-C outside main's own handler (while importing)
    if sys.stderr is not None:
        sys.stderr.write("interrupted\n")
    status = 130
raise SystemExit(status)
