"""The physics traces with float32 matmuls (precision.py): on NVIDIA GPUs JAX's default would be
TF32. Checked on the jaxpr, so it runs on the CPU (where both give float32)."""

import jax
import jax.numpy as jnp
import pytest

from dockgrasp_mjx import config
from dockgrasp_mjx.agents.sac import losses
from dockgrasp_mjx.envs.grasp.env import DockGraspEnv
from dockgrasp_mjx.physics import precision

HIGHEST = "precision=(Precision.HIGHEST, Precision.HIGHEST)"


def _dots(fn, *args) -> tuple[int, int]:
  """(dot_generals, dot_generals with HIGHEST precision) in the jaxpr of fn(*args), nested ones
  (scan, cond, while bodies) included."""
  text = str(jax.make_jaxpr(fn)(*args))
  return text.count("dot_general["), text.count(HIGHEST)


def _dots_without_precision(fn, *args) -> int:
  """dot_generals that name no precision (they would follow JAX's default: TF32 on GPUs)."""
  lines = str(jax.make_jaxpr(fn)(*args)).split("\n")
  blocks = ["\n".join(lines[i : i + 4]) for i, ln in enumerate(lines) if "dot_general[" in ln]
  return sum("precision=" not in b for b in blocks)


def test_decorator_sets_highest_precision_and_leaves_the_default_outside():
  f = lambda a, b: a @ b  # noqa: E731
  x = jnp.ones((3, 3))
  assert _dots(f, x, x) == (1, 0)
  assert _dots(precision.physics(f), x, x) == (1, 1)


@pytest.mark.parametrize("scene", ["static", "dock"])
def test_env_reset_and_step_use_float32_matmuls_everywhere(scene):
  env = DockGraspEnv(config.EnvConfig(sim=config.SimConfig(scene=scene)))
  state = jax.eval_shape(env.reset, jax.random.PRNGKey(0))
  n_step, hi_step = _dots(env.step, state, jnp.zeros(env.action_size))
  # IK, MJX's solver, hull rotations: HIGHEST; MJX's collision code names Precision.HIGH itself
  # for two dots (2 of 245 in the static scene), which the context manager does not override.
  assert n_step > 10 and hi_step >= n_step - 4
  assert _dots_without_precision(env.step, state, jnp.zeros(env.action_size)) == 0
  assert _dots_without_precision(env.reset, jax.random.PRNGKey(0)) == 0


def test_networks_keep_the_default_precision():
  nets = losses.make_nets(config.SACConfig(actor_hidden=(8,), critic_hidden=(8,)), 5)
  params = nets.actor.init(jax.random.PRNGKey(0), jnp.zeros((1, 30)))
  n, hi = _dots(lambda p, o: nets.actor.apply(p, o), params, jnp.zeros((1, 30)))
  assert n >= 2 and hi == 0
