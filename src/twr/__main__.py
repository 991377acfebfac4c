"""``python -m twr``: the same as the ``twr`` command."""

import sys

from .cli import main

sys.exit(main())
