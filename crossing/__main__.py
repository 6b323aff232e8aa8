"""``python -m crossing`` is the ``crossing`` command."""

import sys

from crossing.cli import main

sys.exit(main())
