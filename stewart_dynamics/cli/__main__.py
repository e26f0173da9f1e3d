"""``python -m stewart_dynamics.cli``: the ``stewart-dynamics`` command."""

import sys

from stewart_dynamics.cli import main

sys.exit(main())
