"""``python -m biofilm_cli``: the ``biofilm`` command line."""

import sys

from biofilm_cli.main import main

sys.exit(main())
