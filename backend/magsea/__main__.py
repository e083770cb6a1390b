"""``python -m magsea``: the command line."""

import sys

from magsea.cli import main

sys.exit(main())
