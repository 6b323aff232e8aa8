"""``python -m crossing`` is the ``crossing`` command."""

import sys

try:
    from crossing.cli import main
except KeyboardInterrupt:  # Ctrl-C during start-up imports
    sys.stderr.write("crossing: interrupted\n")
    sys.exit(130)

sys.exit(main())
