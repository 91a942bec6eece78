"""`python -m dockgrasp_mjx ...` is the `dockgrasp` command."""

import sys

from dockgrasp_mjx.cli import main

sys.exit(main())
