"""StowEnv: the cube grasped from the dock, carried over the hull and put down in a bin on the
vessel (brax Env API, pure and batched like the grasp task it extends).

Scenes: "stow" (scene_stow.xml: the dock scene with a bin on a bracket at the hull's gunwale)
and its calm-water twin "stow_static" (scene_stow_static.xml: the bin where the floating one is
in calm water). Action: the grasp task's five numbers (Cartesian top-grasp step and open/close);
the gripper target's box spans the dock's and the bin's (BIN_BOX_MARGIN_M around the bin).
Observation: the grasp task's frame (the paper's 10 numbers, and the hull's IMU fields where
configured) with BIN_FIELDS after it (the bin's floor centre and yaw in the task frame, each
pad's touch), stacked over t, t-1, t-2 -> 48 with the paper's fields.
Reward: rewards.py (staged). Success: the cube at rest in the bin, the gripper open and clear.
The cube knocked below the dock, or a non-finite state, terminates the episode, as in the grasp
task.
"""

from __future__ import annotations

# mjx first: brax imports it too, and the quiet import must be the first (mjx_import.py).
from dockgrasp_mjx.physics.mjx_import import mjx  # isort: skip

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from dockgrasp_mjx import config
from dockgrasp_mjx.envs.grasp import env as grasp_env, rewards as grasp_rewards
from dockgrasp_mjx.envs.stow import rewards

BIN_FIELDS = (
  ("p_bin", 3),  # the bin floor's centre, task frame, m
  ("psi_bin", 1),  # the bin's yaw in the task frame modulo its pi/2 symmetry, rad
  ("touch", 2),  # left, right pad touches the cube (0 / 1)
)
STACK = grasp_env.STACK
ACTION_SIZE = grasp_env.ACTION_SIZE
BIN_BOX_MARGIN_M = 0.15  # the gripper target's box extends this beyond the bin's walls, m
CARRY_TOP_M = 0.45  # the box's top above the bin's floor, m (a carry clears the walls by 0.3 m)
REWARD = rewards.StowReward()
# The least episode length, control steps: the scripted baseline stows the cube in 13.5-16.7 s
# (32 episodes, static scene and mbzirc 2; docs/stow.md), 20 s leaves a margin.
HORIZON = 200


def obs_fields(cfg: config.EnvConfig) -> tuple[tuple[str, int], ...]:
  """The fields of one observation frame of the task `cfg`: the grasp task's, then BIN_FIELDS."""
  return grasp_env.obs_fields(cfg) + BIN_FIELDS


def observation_size(cfg: config.EnvConfig) -> int:
  """Length of the stacked observation (48 with the paper's fields)."""
  return STACK * sum(n for _, n in obs_fields(cfg))


class StowEnv(grasp_env.DockGraspEnv):
  """See the module docstring."""

  def __init__(self, cfg: config.EnvConfig = config.EnvConfig(name="stow")):
    super().__init__(cfg)
    m = self.scene.m
    self._bin_site = m.site("bin").id
    # The walls' inner half width from the model (bin.xml): the +x wall's centre minus its half
    # thickness.
    wall = m.geom("bin_wall_px").id
    self.bin_inner_half_m = float(m.geom_pos[wall][0] - m.geom_size[wall][0])
    self.reward = REWARD
    # The gripper target's box: the grasp task's, widened to hold the bin's calm-water position.
    p_bin0 = self._bin_calm_task()
    grow = self.bin_inner_half_m + BIN_BOX_MARGIN_M
    self.target_lo = (
      jnp.minimum(self.target_lo, jnp.asarray(p_bin0) - grow).at[2].set(self.target_lo[2])
    )
    hi = jnp.maximum(self.target_hi, jnp.asarray(p_bin0) + grow)
    self.target_hi = hi.at[2].set(jnp.maximum(self.target_hi[2], p_bin0[2] + CARRY_TOP_M))
    self.obs_fields = obs_fields(cfg)
    self.frame_size = sum(n for _, n in self.obs_fields)

  def _bin_calm_task(self):
    """The bin floor's centre in the task frame at the scene's home state (calm water), m."""
    s = self.scene
    d = mujoco.MjData(s.m)
    d.qpos[:] = s.home_qpos
    mujoco.mj_kinematics(s.m, d)
    return np.asarray(s.task_rot).T @ (d.site_xpos[self._bin_site] - np.asarray(s.task_pos))

  def measure(self, d: mjx.Data, scene=None) -> dict[str, jax.Array]:
    """The grasp task's measurements and the bin's: its pose, the cube in its frame, the
    cube's speed relative to it and its horizontal distance to the bin's centre."""
    meas = super().measure(d, scene)
    p_bin = self._to_task(d.site_xpos[self._bin_site])
    r_bin = d.site_xmat[self._bin_site].reshape(3, 3)
    p_cube_w = d.xpos[self.scene.cube_body]
    p_in_bin = r_bin.T @ (p_cube_w - d.site_xpos[self._bin_site])
    r_bin_task = self._task_rot.T @ r_bin
    v_cube = d.qvel[self.scene.cube_dof : self.scene.cube_dof + 3]  # world linear (free joint)
    v_bin = self._bin_velocity(d)
    half = self.rest_z(scene) - self.support_z(scene)
    meas.update(
      p_bin=p_bin,
      psi_bin=grasp_env.wrap(jnp.arctan2(r_bin_task[1, 0], r_bin_task[0, 0]), jnp.pi / 2),
      p_in_bin=p_in_bin,
      cube_half_m=half,
      bin_distance_m=jnp.linalg.norm(p_in_bin[:2]),
      speed_in_bin_m_s=jnp.linalg.norm(v_cube - v_bin),
      touch=jnp.stack([meas["touch_left"], meas["touch_right"]]).astype(jnp.float32),
    )
    return meas

  def _bin_velocity(self, d: mjx.Data) -> jax.Array:
    """World velocity of the bin floor's centre, m/s (zero in a fixed-base scene)."""
    s = self.scene
    if not s.floating:
      return jnp.zeros(3)
    qv = d.qvel[s.hull_dof : s.hull_dof + 6]  # world linear at the origin, body angular
    rot = d.xmat[s.hull_body].reshape(3, 3)
    return qv[:3] + jnp.cross(rot @ qv[3:], d.site_xpos[self._bin_site] - d.xpos[s.hull_body])

  def stage(self, meas: dict[str, jax.Array]) -> dict[str, jax.Array]:
    """The stage flags of measurements `meas`: grasped, placed, released, success."""
    cfg = self.reward
    both = grasp_rewards.grasped(meas["touch_left"], meas["touch_right"])
    touching = meas["touch_left"] | meas["touch_right"]
    placed = rewards.in_bin(cfg, meas["p_in_bin"], meas["cube_half_m"], self.bin_inner_half_m)
    release = rewards.released(cfg, placed, touching, meas["g_state"], meas["distance"])
    success = rewards.is_success(
      cfg, placed, touching, meas["g_state"], meas["distance"], meas["speed_in_bin_m_s"]
    )
    return {"grasped": both, "placed": placed, "released": release, "success": success}

  RESET_METRICS = grasp_env.DockGraspEnv.RESET_METRICS + ("bin_distance_m",)

  def outcome(self, meas: dict[str, jax.Array]) -> tuple[jax.Array, dict[str, jax.Array]]:
    """The staged reward (rewards.terms) and the metrics: the grasp task's keys, with success
    the stow's, and "placed" and "bin_distance_m"."""
    st = self.stage(meas)
    named = rewards.terms(
      self.cfg.reward,
      self.reward,
      meas["distance"],
      st["grasped"],
      meas["lift_m"],
      meas["bin_distance_m"],
      st["placed"],
      st["released"],
      st["success"],
    )
    own = {f"reward/{k}": v for k, v in named.items()}
    own.update(
      success=st["success"].astype(jnp.float32),
      distance=meas["distance"],
      lift_m=meas["lift_m"],
      grasped=st["grasped"].astype(jnp.float32),
      placed=st["placed"].astype(jnp.float32),
      bin_distance_m=meas["bin_distance_m"],
    )
    return rewards.total(named), own
