"""``python -m fxst``: the ``fxst`` command line."""

import sys

from fxst.cli import main

sys.exit(main())
