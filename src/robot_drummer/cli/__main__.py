"""``python -m robot_drummer.cli``: the same as the ``robot-drummer`` script."""

import sys

from robot_drummer.cli import main

sys.exit(main())
