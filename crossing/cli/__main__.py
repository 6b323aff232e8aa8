"""``python -m crossing.cli`` is the ``crossing`` command (as ``python -m crossing``)."""

import sys

from crossing.cli import main

sys.exit(main())
