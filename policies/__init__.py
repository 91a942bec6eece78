"""Package data: the shipped policies, in the wheel as dockgrasp_mjx.policies (see resources.py)."""
