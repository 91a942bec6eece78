"""`python train.py ...` is `dockgrasp train ...` (`python train.py sweep ...` is `dockgrasp sweep`).

See dockgrasp_mjx/cli/__init__.py for examples, and `python train.py --help`.
"""

import sys

from dockgrasp_mjx import cli

if __name__ == "__main__":
  argv = sys.argv[1:]
  if argv[:1] == ["sweep"]:
    sys.exit(cli.sweep_main(argv[1:]))
  sys.exit(cli.train_main(argv))
