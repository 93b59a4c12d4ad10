"""``python -m plastr.cli``: the ``plastr`` command."""

import sys

from .command_line import main

sys.exit(main())
