"""``python -m loadopt_ros.ros``: the same as the ``loadopt_node`` executable."""

import sys

from .node import main

sys.exit(main())
