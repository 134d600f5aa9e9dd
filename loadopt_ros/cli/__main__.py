"""``python -m loadopt_ros.cli``: the same as the ``loadopt`` command."""

import sys

from . import main

sys.exit(main())
