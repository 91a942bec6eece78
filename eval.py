"""`python eval.py ...` is `dockgrasp eval ...`: dockgrasp_mjx/cli/eval.py (its --help, examples).

python eval.py policy --sea-states 0 1 2 --episodes 1000 --md results.md --plot plots/
python eval.py scripted --sea-states 0 1 2 --episodes 1000 --json scripted.json
python eval.py table a.json b.json --group static='seed_*' --group waves='member_*' --md t.md
"""

import sys

from dockgrasp_mjx.cli.eval import main

if __name__ == "__main__":
  sys.exit(main())
