"""``python -m nrftc`` = the ``nrftc`` command."""

import sys

from .cli import main

sys.exit(main())
