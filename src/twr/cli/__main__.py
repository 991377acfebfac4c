"""``python -m twr.cli``: the same as the ``twr`` command."""

import sys

from . import main

sys.exit(main())
