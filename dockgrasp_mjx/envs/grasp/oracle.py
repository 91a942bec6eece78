"""A privileged oracle: the scripted controller (envs/grasp/scripted.py) that also reads the waves,
including their future, to time its grasp.

The task is judged at the episode's last step (the cube grasped and >= 20 cm above its rest
height), and the learned and scripted agents lose the cube while holding it in rough seas. The
oracle therefore waits, hovering aligned above the cube, and starts its descent, grasp and lift
at the start time that leaves the calmest arm-base motion for the rest of the episode:
  - the candidate starts are `lead_s` seconds before the episode's end (its length is known:
    env.cfg.horizon);
  - each candidate's cost is the mean square vertical velocity of the sea surface at the arm
    base's calm position from that start to the end (finite differences of waves.elevation on the
    episode's WaveParams: the future waves, which no real controller has); the hull follows
    waves longer than itself, so this is a proxy of the arm base's heave and pitch;
  - the start is the candidate of least cost, recomputed identically at every step (the
    controller stays stateless); once gripped it holds and lifts as the scripted one does.
In calm water every candidate costs 0 and the first (the earliest) is taken.

It acts through the same 5-D actions and servo limits as every agent, so its success is what a
controller with perfect wave foresight and this timing rule achieves: a lower bound on the
task's ceiling, not the ceiling itself (studies/arm_reach.py gives a kinematic upper
bound).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from dockgrasp_mjx.envs.grasp import scripted
from dockgrasp_mjx.envs.grasp.env import DockGraspEnv
from dockgrasp_mjx.physics import waves as waves_lib


@dataclasses.dataclass(frozen=True)
class OracleConfig:
  """Timing of the oracle's grasp."""

  lead_s: tuple[float, ...] = tuple(float(x) for x in np.arange(14.0, 4.0, -1.0))
  """candidate starts of the grasp, s before the episode's end, earliest first (ties go to the earlier start; one before the episode's start is at once)"""
  sample_dt_s: float = 0.25
  """spacing of the future samples of the sea-surface velocity, s"""
  hover_m: float = 0.18
  """hover height above the cube while waiting, m (the scripted approach's once started)"""
  scripted: scripted.ScriptedConfig = scripted.ScriptedConfig()
  """the scripted controller's thresholds (descend, close, lift)"""


def start_time(env: DockGraspEnv, wave, cfg: OracleConfig = OracleConfig()) -> jax.Array:
  """The oracle's grasp start (s) for an episode's WaveParams `wave`: the candidate of the least
  mean square sea-surface vertical velocity at the arm base's calm xy from it to the end."""
  end = env.cfg.horizon * env.cfg.ctrl_dt
  starts = np.clip(end - np.asarray(cfg.lead_s), 0.0, end)
  ts = np.arange(0.0, end + 1e-9, cfg.sample_dt_s)
  xy = jnp.asarray(env.scene.task_pos[:2])
  h = 0.5 * cfg.sample_dt_s
  tt = jnp.asarray(ts)
  vz = (waves_lib.elevation(wave, xy, tt + h) - waves_lib.elevation(wave, xy, tt - h)) / (2 * h)
  after = jnp.asarray(ts[None, :] >= starts[:, None], jnp.float32)  # (candidates, samples)
  cost = (after @ vz**2) / jnp.maximum(after.sum(1), 1.0)
  return jnp.asarray(starts)[jnp.argmin(cost)]


def timed(inner, cfg: OracleConfig = OracleConfig()):
  """Any evaluation policy `inner(params, env, state) -> action` with the oracle's timing: it
  hovers aligned above the cube (the scripted controller's hover, privileged cube pose) until the
  oracle's start time, then `inner` acts. Separates what timing buys from what grasping does."""
  hover = dataclasses.replace(cfg.scripted, hover_m=cfg.hover_m)

  def policy(params, env, state):
    ps = state.pipeline_state
    wait = ps.data.time < start_time(env, ps.wave, cfg)
    a_wait = scripted.action(env, state, hover, wait=jnp.array(True))
    return jnp.where(wait, a_wait, inner(params, env, state))

  return policy


def policy(cfg: OracleConfig = OracleConfig()):
  """The oracle as an evaluation policy `(params, env, state) -> action` (params unused): the
  scripted controller with the oracle's timing."""
  return timed(lambda params, env, state: scripted.action(env, state, cfg.scripted), cfg)
