"""The paper's task: a top grasp of the cube and a 20 cm lift, from the static training scene or
from the dock beside the moving hull (env.py; rewards.py, the scripted baseline scripted.py and
the privileged wave-timing oracle oracle.py)."""

from dockgrasp_mjx.envs.grasp import env, oracle, scripted
from dockgrasp_mjx.envs.registry import EnvSpec

SPEC = EnvSpec(
  name="grasp",
  summary="the paper's top grasp and 20 cm lift of a cube (static scene or from the dock at sea)",
  make=env.DockGraspEnv,
  scenes={"static": "static", "dock": "dock"},
  action_size=env.ACTION_SIZE,
  observation_size=env.observation_size,
  check=env.check_scene,
  reset_keys=env.reset_keys,
  baselines={"scripted": scripted.policy, "oracle": oracle.policy},
  observation_index=env.observation_index,
  timed=oracle.timed,
  legend="grasped and >= {lift:g} cm above the support at the last step",
  paper=True,
)
