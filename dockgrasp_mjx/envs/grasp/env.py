"""DockGraspEnv: the paper's top-grasp task as a pure, batched MJX environment (brax Env API).

Action a in [-1, 1]^5 = (dx, dy, dz, dpsi, g):
  gripper target = current grasp pose (task frame) + beta * a * step_unit (m for x, y, z; rad for
  yaw), pointing down; g = -1 closed, +1 open (finger target (g + 1)/2 * 1.047 rad).
  The target goes through top-grasp IK computed on the hull's current pose, then the joints'
  velocity limits (x speed_scale) bound how far the servo targets move per control step.
Observation: the paper's 10 numbers (OBS_FIELDS, task frame) stacked over t, t-1, t-2 -> 30;
with EnvConfig.obs_hull_velocity each frame also holds the hull's velocity (HULL_VELOCITY_FIELDS,
task frame) -> 16 x 3 = 48, with obs_hull_attitude its up axis (HULL_ATTITUDE_FIELDS) -> +3 per
frame: what a vessel's IMU measures.
Reward: rewards.py. Success: grasped and lifted >= 20 cm. Time-outs are truncations
(info["truncation"] = 1 with done = 1); a cube knocked off the support or a non-finite state
terminates (done = 1, truncation = 0).
`reset(key, difficulty=None, scene=None)`: `difficulty` in [0, 1] caps a randomised sea state, current and
scene parameters (SimConfig.randomize; the trainer's curriculum); info["sea_state"],
info["current_speed"] and info["current_direction_rad"] (its base direction) record what the
episode drew. With scene ranges (randomize.scene_ranges) the episode's support offset, cube edge,
mass and friction are drawn at reset into pipeline_state.scene (physics/sim.py steps on that
episode's model) and copied to info (SCENE_INFO); the cube's reset height, the lift of rewards
and success, the fallen-cube termination and the gripper target's z range follow the episode's
support height and cube edge. The observation does not carry them (the paper's 30 numbers).

Positions and contacts seen by an observation are those of the last physics substep's forward
pass (5 ms before the end of the control step).
"""

from __future__ import annotations

import dataclasses

# mjx first: brax imports it too, and the quiet import must be the first (mjx_import.py).
from dockgrasp_mjx.physics.mjx_import import mjx  # isort: skip

import jax
import jax.numpy as jnp
import numpy as np
from brax.envs import base as brax_base

from dockgrasp_mjx import config
from dockgrasp_mjx.envs.grasp import rewards
from dockgrasp_mjx.physics import (
  kinematics,
  precision,
  randomization,
  scene as scene_lib,
  scene_params,
  sim as sim_lib,
)

# Layout of one observation frame; the stacked observation is [frame_t, frame_t-1, frame_t-2].
OBS_FIELDS = (
  ("p_cube", 3),  # cube centre, task frame, m
  ("p_gripper", 3),  # grasp centre, task frame, m
  ("distance", 1),  # |p_cube - p_gripper|, m
  ("g_state", 1),  # finger opening mapped to [-1 closed, +1 open]
  ("psi_gripper", 1),  # gripper yaw, rad, in [-pi, pi)
  ("psi_cube", 1),  # cube yaw modulo its pi/2 symmetry, rad, in [-pi/4, pi/4)
)
# Appended to each frame with EnvConfig.obs_hull_velocity (zeros in the static scene).
HULL_VELOCITY_FIELDS = (
  ("hull_lin_vel", 3),  # hull origin's linear velocity, task frame, m/s
  ("hull_ang_vel", 3),  # hull angular velocity, task frame, rad/s
)
# Appended after them with EnvConfig.obs_hull_attitude ((0, 0, 1) in the static scene).
HULL_ATTITUDE_FIELDS = (("hull_up", 3),)  # the hull's z axis, task frame: its roll and pitch
FRAME_SIZE = sum(n for _, n in OBS_FIELDS)
# info keys of the drawn scene parameters (with scene ranges only), as randomization.SceneDraw.
SCENE_INFO = randomization.SCENE_FIELDS
STACK = 3
OBS_SIZE = FRAME_SIZE * STACK
ACTION_SIZE = 5


def obs_fields(cfg: config.EnvConfig) -> tuple[tuple[str, int], ...]:
  """The fields of one observation frame of the task `cfg`."""
  return (
    OBS_FIELDS
    + (HULL_VELOCITY_FIELDS if cfg.obs_hull_velocity else ())
    + (HULL_ATTITUDE_FIELDS if cfg.obs_hull_attitude else ())
  )


def observation_size(cfg: config.EnvConfig) -> int:
  """Length of the stacked observation of the task `cfg` (30: the paper's; 48 with
  obs_hull_velocity, 39 with obs_hull_attitude, 57 with both)."""
  return STACK * sum(n for _, n in obs_fields(cfg))


def observation_index(source: config.EnvConfig, target: config.EnvConfig) -> np.ndarray:
  """Where each entry of `source`'s stacked observation sits in `target`'s: (observation_size
  of source,) indices, for starting a run with more observation fields from a run with fewer
  (checkpoints.restore_networks). Raises ValueError if `target` lacks a field of `source`."""
  src = obs_slices(obs_fields(source))
  tgt = obs_slices(obs_fields(target))
  missing = [name for name in src if name not in tgt]
  if missing:
    raise ValueError(
      f"the observation here lacks {', '.join(missing)} of the source run; start from a run "
      "whose observation fields are a subset of this one's (env.obs_hull_velocity / "
      "env.obs_hull_attitude)"
    )
  frame = np.concatenate([np.arange(tgt[name].start, tgt[name].stop) for name in src])
  tgt_frame = sum(n for _, n in obs_fields(target))
  return np.concatenate([k * tgt_frame + frame for k in range(STACK)])


def obs_slices(fields=OBS_FIELDS) -> dict[str, slice]:
  """Field name -> slice into one observation frame (default: the paper's frame)."""
  out, i = {}, 0
  for name, n in fields:
    out[name] = slice(i, i + n)
    i += n
  return out


def reset_keys(rng: jax.Array) -> tuple[jax.Array, jax.Array]:
  """(cube key, sea key) that `DockGraspEnv.reset(rng)` draws the cube pose and the sea from: the
  sea key goes to `Sim.reset`, whose waves without sea-state randomisation are
  `sim.sample_waves(cfg.sim.waves, sea key)` (evaluation draws them beside reset this way)."""
  k_cube, k_sea = jax.random.split(rng)
  return k_cube, k_sea


def check_scene(cfg: config.EnvConfig) -> None:
  """The model-dependent checks of cfg.sim.scene_params (scene_params.check: the cube against the
  gripper's opening, the support offset against the arm's reach over the cube region and the
  success lift), and the same for the ends of randomize's support offset and cube edge ranges
  (every combination of them: the bounds are linear in both, so the whole ranges then pass, and
  so do a curriculum's shrunk ones); ValueError with one line that names the fix. Nothing is
  loaded at the defaults."""
  args = (cfg.cube_region_x, cfg.cube_region_y, cfg.reward.success_lift_m)
  p = cfg.sim.scene_params
  scene_params.check(cfg.sim.scene, p, *args)
  ranges = cfg.sim.randomize.scene_ranges
  if "support_offset_m" not in ranges and "cube_edge_m" not in ranges:
    return
  edge0 = p.cube_edge_m
  if edge0 is None:
    edge0 = 2.0 * scene_lib.load_scene(cfg.sim.scene).cube_half_m
  names = {}
  offsets, edges = (p.support_offset_m,), (edge0,)
  if "support_offset_m" in ranges:
    offsets = ranges["support_offset_m"]
    names["support_offset_m"] = "an end of randomize.support_offset_range_m"
  if "cube_edge_m" in ranges:
    edges = ranges["cube_edge_m"]
    names["cube_edge_m"] = "an end of randomize.cube_edge_range_m"
  for o in offsets:
    for e in edges:
      corner = dataclasses.replace(p, support_offset_m=float(o), cube_edge_m=float(e))
      scene_params.check(cfg.sim.scene, corner, *args, names=names)


def wrap(angle: jax.Array, period: float) -> jax.Array:
  """Wraps to [-period/2, period/2)."""
  return (angle + period / 2) % period - period / 2


class DockGraspEnv(brax_base.Env):
  """See the module docstring. `reset(key) -> State`, `step(state, action) -> State`."""

  def __init__(self, cfg: config.EnvConfig = config.EnvConfig()):
    cfg.validate()
    check_scene(cfg)
    self.cfg = cfg
    self.sim = sim_lib.Sim(cfg.sim)  # its scene has cfg.sim.scene_params applied
    s = self.sim.scene
    self.scene = s
    self._task_pos = jnp.asarray(s.task_pos)
    self._task_rot = jnp.asarray(s.task_rot)
    self._vmax = jnp.asarray(kinematics.ARM_VELOCITY_LIMITS) * cfg.speed_scale
    self._finger_vmax = kinematics.FINGER_VELOCITY_LIMIT * cfg.speed_scale
    # The support height and cube of the scene with cfg.sim.scene_params applied: the cube's rest
    # height, the lift of rewards and success and the target box follow them.
    self._support_z = s.support_z_task
    half = s.cube_half_m
    # Workspace box of the gripper target in the task frame (m): keeps IK targets reachable and
    # the pads above the support (pad bottoms are 0.015 m below the grasp centre).
    self.target_lo = jnp.array([cfg.workspace_x[0], cfg.workspace_y[0], self._support_z + 0.02])
    self.target_hi = jnp.array(
      [cfg.workspace_x[1], cfg.workspace_y[1], self._support_z + cfg.workspace_z_top_m]
    )
    self._rest_z = self._support_z + half
    # Scene ranges: the support height and cube edge are the episode's (info / SceneDraw), the
    # constants above those of the fixed scene_params they move from.
    self._offset0 = cfg.sim.scene_params.support_offset_m
    edges = (2.0 * half,) + cfg.sim.randomize.scene_ranges.get("cube_edge_m", ())
    # The largest cube edge an episode can have, m (the scripted controller's opening).
    self.cube_edge_max_m = max(edges)
    g = s.geom
    self._pad_l, self._pad_r, self._cube = g["pad_left"], g["pad_right"], g["cube"]
    self.obs_fields = obs_fields(cfg)
    self.frame_size = sum(n for _, n in self.obs_fields)

  # -- brax Env interface ------------------------------------------------------------------------
  @property
  def observation_size(self) -> int:
    return STACK * self.frame_size

  @property
  def action_size(self) -> int:
    return ACTION_SIZE

  @property
  def backend(self) -> str:
    return "mjx"

  # -- measurements ------------------------------------------------------------------------------
  def _to_task(self, p_world: jax.Array) -> jax.Array:
    return self._task_rot.T @ (p_world - self._task_pos)

  def _touch(self, d: mjx.Data, pad: int) -> jax.Array:
    c = d._impl.contact  # pylint: disable=protected-access
    hit = ((c.geom[:, 0] == pad) & (c.geom[:, 1] == self._cube)) | (
      (c.geom[:, 1] == pad) & (c.geom[:, 0] == self._cube)
    )
    return jnp.any(hit & (c.dist < self.cfg.reward.touch_margin_m))

  def support_z(self, scene: randomization.SceneDraw | None = None):
    """The support height of an episode in the task frame, m (`scene`: its pipeline_state.scene;
    None: the run's fixed scene)."""
    if scene is None:
      return self._support_z
    return self._support_z + (scene.support_offset_m - self._offset0)

  def rest_z(self, scene: randomization.SceneDraw | None = None):
    """The cube centre's rest height of an episode in the task frame, m (as support_z)."""
    if scene is None:
      return self._rest_z
    return self.support_z(scene) + 0.5 * scene.cube_edge_m

  def measure(
    self, d: mjx.Data, scene: randomization.SceneDraw | None = None
  ) -> dict[str, jax.Array]:
    """Task-frame quantities of one environment (privileged state); `scene` is its episode's
    pipeline_state.scene (the lift is measured from its rest height)."""
    s = self.scene
    p_g = self._to_task(d.site_xpos[s.grasp_site])
    r_g = self._task_rot.T @ d.site_xmat[s.grasp_site].reshape(3, 3)
    p_c = self._to_task(d.xpos[s.cube_body])
    r_c = self._task_rot.T @ d.xmat[s.cube_body].reshape(3, 3)
    q_f = d.qpos[s.finger_qpos]
    return {
      "p_gripper": p_g,
      "r_gripper": r_g,
      "psi_gripper": wrap(kinematics.gripper_yaw(r_g), 2 * jnp.pi),
      "p_cube": p_c,
      "psi_cube": wrap(jnp.arctan2(r_c[1, 0], r_c[0, 0]), jnp.pi / 2),
      "distance": jnp.linalg.norm(p_c - p_g),
      "g_state": 2.0 * jnp.mean(q_f) / kinematics.FINGER_OPEN_RAD - 1.0,
      "touch_left": self._touch(d, self._pad_l),
      "touch_right": self._touch(d, self._pad_r),
      "lift_m": p_c[2] - self.rest_z(scene),
    }

  def hull_velocity(self, d: mjx.Data) -> dict[str, jax.Array]:
    """Hull linear (m/s) and angular (rad/s) velocity in the task frame (zeros without a hull)."""
    s = self.scene
    if not s.floating:
      return {"hull_lin_vel": jnp.zeros(3), "hull_ang_vel": jnp.zeros(3)}
    qv = d.qvel[s.hull_dof : s.hull_dof + 6]  # world linear, body angular (MuJoCo free joint)
    rot = d.xmat[s.hull_body].reshape(3, 3)
    return {
      "hull_lin_vel": self._task_rot.T @ qv[:3],
      "hull_ang_vel": self._task_rot.T @ (rot @ qv[3:]),
    }

  def hull_attitude(self, d: mjx.Data) -> dict[str, jax.Array]:
    """The hull's up axis in the task frame ((0, 0, 1) without a hull)."""
    s = self.scene
    if not s.floating:
      return {"hull_up": jnp.array([0.0, 0.0, 1.0])}
    return {"hull_up": self._task_rot.T @ d.xmat[s.hull_body].reshape(3, 3)[:, 2]}

  def frame(self, meas: dict[str, jax.Array], d: mjx.Data | None = None) -> jax.Array:
    """One observation frame (frame_size,) in the order of obs_fields; `d` is needed for the
    hull velocity and attitude fields."""
    if self.cfg.obs_hull_velocity:
      meas = dict(meas, **self.hull_velocity(d))
    if self.cfg.obs_hull_attitude:
      meas = dict(meas, **self.hull_attitude(d))
    return jnp.concatenate(
      [jnp.atleast_1d(meas[name]).astype(jnp.float32) for name, _ in self.obs_fields]
    )

  # -- reset / step ------------------------------------------------------------------------------
  def cube_pose(
    self, key: jax.Array, scene: randomization.SceneDraw | None = None
  ) -> tuple[jax.Array, jax.Array]:
    """Random cube centre (task frame, m) on the support and yaw (rad) in [-pi, pi); `scene`:
    the episode's drawn scene parameters (None: the run's fixed scene)."""
    kx, ky, kyaw = jax.random.split(key, 3)
    x = jax.random.uniform(
      kx, (), minval=self.cfg.cube_region_x[0], maxval=self.cfg.cube_region_x[1]
    )
    y = jax.random.uniform(
      ky, (), minval=self.cfg.cube_region_y[0], maxval=self.cfg.cube_region_y[1]
    )
    yaw = jax.random.uniform(kyaw, (), minval=-jnp.pi, maxval=jnp.pi)
    z = self.rest_z(scene) - scene_lib.CUBE_START_PENETRATION_M
    return jnp.array([x, y, z]), yaw

  @precision.physics
  def reset(
    self,
    rng: jax.Array,
    difficulty: jax.Array | None = None,
    scene: randomization.SceneDraw | None = None,
  ) -> brax_base.State:
    """`scene`: the episode's scene parameters instead of those drawn from `rng` (an env with
    scene ranges on every parameter: rollouts.scene_override_config)."""
    k_cube, k_wave = reset_keys(rng)
    if scene is None:
      scene = self.sim.sample_scene(k_wave, difficulty)  # None without scene ranges
    p_task, yaw = self.cube_pose(k_cube, scene)
    s = self.scene
    p_world = self._task_pos + self._task_rot @ p_task
    yaw_world = yaw + jnp.arctan2(self._task_rot[1, 0], self._task_rot[0, 0])
    quat = jnp.array([jnp.cos(yaw_world / 2), 0.0, 0.0, jnp.sin(yaw_world / 2)])
    qpos = jnp.asarray(s.home_qpos, dtype=jnp.float32)
    qpos = qpos.at[s.cube_qpos : s.cube_qpos + 3].set(p_world)
    qpos = qpos.at[s.cube_qpos + 3 : s.cube_qpos + 7].set(quat)
    ps = self.sim.reset(k_wave, qpos, difficulty, scene)
    meas = self.measure(ps.data, scene)
    f = self.frame(meas, ps.data)
    zero = jnp.zeros(())
    _, own = self.outcome(meas)
    metrics = {k: jnp.zeros_like(v) for k, v in own.items()}
    metrics.update({k: own[k] for k in self.RESET_METRICS})
    info = {
      "steps": jnp.zeros((), jnp.int32),
      "truncation": zero,
      "success": zero,
      "sea_state": ps.sea_state,
      "current_speed": ps.current.speed_m_s,
      "current_direction_rad": ps.current.direction_rad,
    }
    if scene is not None:
      info.update({k: getattr(scene, k) for k in SCENE_INFO})
    return brax_base.State(
      pipeline_state=ps, obs=jnp.tile(f, STACK), reward=zero, done=zero, metrics=metrics, info=info
    )

  def control(
    self, d: mjx.Data, action: jax.Array, scene: randomization.SceneDraw | None = None
  ) -> jax.Array:
    """(nu,) servo targets for `action` from the current data (IK on the current base pose);
    `scene`: the episode's drawn scene parameters (the target's z range follows its support)."""
    cfg, s = self.cfg, self.scene
    a = jnp.clip(action, -1.0, 1.0)
    meas = self.measure(d, scene)
    target = meas["p_gripper"] + cfg.beta * a[:3] * cfg.step_unit_m
    lo, hi = self.target_lo, self.target_hi
    if scene is not None:
      dz = jnp.zeros(3).at[2].set(self.support_z(scene) - self._support_z)
      lo, hi = lo + dz, hi + dz
    target = jnp.clip(target, lo, hi)
    yaw = meas["psi_gripper"] + cfg.beta * a[3] * cfg.step_unit_rad
    r_task = kinematics.top_grasp_rotation(yaw)
    base_pos = d.xpos[s.arm_base_body]
    base_rot = d.xmat[s.arm_base_body].reshape(3, 3)
    p_base, r_base = kinematics.task_to_base(
      self._task_pos, self._task_rot, base_pos, base_rot, target, r_task
    )
    q_prev = d.ctrl[s.arm_act]
    q_ik = kinematics.solve_ik(s.chain, q_prev, p_base, r_base, iterations=4)
    q_arm = kinematics.rate_limit(q_ik, q_prev, self._vmax, cfg.ctrl_dt)
    f_prev = d.ctrl[s.finger_act]
    f_target = 0.5 * (a[4] + 1.0) * kinematics.FINGER_OPEN_RAD
    f_new = kinematics.rate_limit(jnp.full(2, f_target), f_prev, self._finger_vmax, cfg.ctrl_dt)
    return d.ctrl.at[s.arm_act].set(q_arm).at[s.finger_act].set(f_new)

  # Metrics a reset records as measured (the others start at zero).
  RESET_METRICS = ("distance", "lift_m")

  def outcome(self, meas: dict[str, jax.Array]) -> tuple[jax.Array, dict[str, jax.Array]]:
    """The reward of measurements `meas` and the env's own metrics: each reward term
    ("reward/<name>"), "success", "grasped", "distance", "lift_m" (and an extending task's)."""
    named = rewards.terms(
      self.cfg.reward,
      meas["distance"],
      meas["psi_cube"],
      meas["psi_gripper"],
      meas["touch_left"],
      meas["touch_right"],
      meas["lift_m"],
    )
    both = rewards.grasped(meas["touch_left"], meas["touch_right"])
    own = {f"reward/{k}": v for k, v in named.items()}
    own.update(
      success=rewards.is_success(self.cfg.reward, both, meas["lift_m"]).astype(jnp.float32),
      distance=meas["distance"],
      lift_m=meas["lift_m"],
      grasped=both.astype(jnp.float32),
    )
    return rewards.total(named), own

  @precision.physics
  def step(self, state: brax_base.State, action: jax.Array) -> brax_base.State:
    cfg = self.cfg
    ps = state.pipeline_state
    ctrl = self.control(ps.data, action, ps.scene)
    ps = self.sim.step(ps, ctrl, cfg.n_substeps)
    meas = self.measure(ps.data, ps.scene)
    reward, own = self.outcome(meas)
    steps = state.info["steps"] + 1
    finite = jnp.all(jnp.isfinite(ps.data.qpos)) & jnp.all(jnp.isfinite(ps.data.qvel))
    fell = meas["p_cube"][2] < self.support_z(ps.scene) - 0.2
    terminal = jnp.logical_or(~finite, fell)
    timeout = steps >= cfg.horizon
    done = jnp.logical_or(terminal, timeout).astype(jnp.float32)
    truncation = jnp.logical_and(timeout, ~terminal).astype(jnp.float32)
    reward = jnp.where(finite, reward, 0.0)
    obs = jnp.concatenate([self.frame(meas, ps.data), state.obs[: self.frame_size * (STACK - 1)]])
    obs = jnp.where(finite, obs, 0.0)
    # Only the env's own keys are overwritten: keys that a wrapper put into metrics or info
    # (brax's EvalWrapper: metrics["reward"], info["eval_metrics"]; EpisodeWrapper and
    # AutoResetWrapper: info["episode_metrics"], ...) survive the step, so the state keeps its
    # pytree structure (the carry of brax's and the rollouts' lax.scan).
    metrics = {**state.metrics, **own}
    info = dict(state.info, steps=steps, truncation=truncation, success=own["success"])
    return state.replace(
      pipeline_state=ps, obs=obs, reward=reward, done=done, metrics=metrics, info=info
    )


def make_batched(env: DockGraspEnv):
  """jit(vmap) reset and step for a batch: reset(keys (B, 2)), step(states, actions (B, 5))."""
  return jax.jit(jax.vmap(env.reset)), jax.jit(jax.vmap(env.step))
