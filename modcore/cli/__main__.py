"""``python -m modcore.cli``: the ``modcore`` command."""

import sys

from modcore.cli import main

sys.exit(main())
