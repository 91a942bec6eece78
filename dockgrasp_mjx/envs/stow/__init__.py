"""The retrieval completed: the cube grasped from the dock, carried over the moving hull and put
down in a bin on the vessel (env.py; the staged reward rewards.py, the scripted baseline
scripted.py). Its scenes, "stow" at sea and "stow_static" in calm water, are registered here."""

from dockgrasp_mjx.physics import scene

scene.register("stow", scene.SceneFile("scene_stow.xml"))
scene.register(
  "stow_static", scene.SceneFile("scene_stow_static.xml", floating=False, base_from="stow")
)

from dockgrasp_mjx.envs.grasp import env as grasp_env  # noqa: E402
from dockgrasp_mjx.envs.registry import EnvSpec  # noqa: E402
from dockgrasp_mjx.envs.stow import env, scripted  # noqa: E402

SPEC = EnvSpec(
  name="stow",
  summary="grasp the cube on the dock, carry it over the hull and put it down in a bin on the vessel",
  make=env.StowEnv,
  scenes={"static": "stow_static", "dock": "stow"},
  action_size=env.ACTION_SIZE,
  observation_size=env.observation_size,
  check=grasp_env.check_scene,
  reset_keys=grasp_env.reset_keys,
  baselines={"scripted": scripted.policy},
  legend="the cube at rest in the bin, the gripper open and clear of it, at the last step",
  horizon=env.HORIZON,
)
