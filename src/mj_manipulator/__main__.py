"""``python -m mj_manipulator``."""

import sys

from mj_manipulator.apps.cli import main

sys.exit(main())
