"""Package data: the MJCF scenes (mjcf/), shipped in the wheel as dockgrasp_mjx.assets."""
