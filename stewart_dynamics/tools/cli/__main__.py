"""``python -m stewart_dynamics.tools.cli``: the ``stewart-dynamics`` command."""

import sys

from stewart_dynamics.tools.cli import main

sys.exit(main())
