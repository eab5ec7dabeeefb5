"""``python -m fxst.cli``."""

import sys

from fxst.cli import main

sys.exit(main())
