"""Reward terms against hand-worked values (seed §3.3)."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

from dockgrasp_mjx import config
from dockgrasp_mjx.envs.grasp import rewards

CFG = config.RewardConfig()


@pytest.mark.parametrize(
  "d, expected", [(0.0, 1.0), (0.1, 1 - math.tanh(0.166)), (1.0, 1 - math.tanh(1.66)), (10.0, 0.0)]
)
def test_reach(d, expected):
  assert float(rewards.reach(CFG, jnp.float32(d))) == pytest.approx(expected, abs=1e-6)


@pytest.mark.parametrize(
  "pc, pg, expected",
  [(0.3, 0.3, 1.0), (0.5, 0.0, 1 - math.tanh(0.5)), (-0.7, 0.1, 1 - math.tanh(0.8))],
)
def test_orient(pc, pg, expected):
  assert float(rewards.orient(CFG, jnp.float32(pc), jnp.float32(pg))) == pytest.approx(
    expected, abs=1e-6
  )


def test_staged_bonuses_hand_worked():
  """(touch_left, touch_right, lift) -> touch + lift + success bonuses."""
  cases = [
    (False, False, 0.5, 0.0),  # lifted but not held: nothing
    (True, False, 0.3, 0.0),  # one finger: nothing
    (True, True, 0.0, 0.5),  # both touch on the support
    (True, True, 0.009, 0.5),  # below the 1 cm lift threshold
    (True, True, 0.01, 2.5),  # lifted 1 cm: +0.5 +2
    (True, True, 0.199, 2.5),
    (True, True, 0.20, 7.5),  # 20 cm: +0.5 +2 +5
    (True, True, 0.45, 7.5),
  ]
  for tl, tr, lift, expected in cases:
    t = rewards.terms(
      CFG,
      jnp.float32(0.0),
      jnp.float32(0.0),
      jnp.float32(0.0),
      jnp.bool_(tl),
      jnp.bool_(tr),
      jnp.float32(lift),
    )
    staged = float(t["touch"] + t["lift"] + t["success"])
    assert staged == pytest.approx(expected), (tl, tr, lift)
    assert float(rewards.total(t)) == pytest.approx(expected + 2.0)  # reach 1 + orient 1


def test_total_is_the_sum_of_named_terms():
  t = rewards.terms(
    CFG,
    jnp.float32(0.2),
    jnp.float32(0.1),
    jnp.float32(-0.2),
    jnp.bool_(True),
    jnp.bool_(True),
    jnp.float32(0.05),
  )
  expected = (1 - math.tanh(1.66 * 0.2)) + (1 - math.tanh(0.3)) + 0.5 + 2.0
  assert float(rewards.total(t)) == pytest.approx(expected, abs=1e-6)
  assert set(t) == set(rewards.TERMS)


def test_thresholds_come_from_config():
  cfg = config.RewardConfig(success_lift_m=0.1, success_bonus=1.0)
  assert bool(rewards.is_success(cfg, jnp.bool_(True), jnp.float32(0.15)))
  assert not bool(rewards.is_success(CFG, jnp.bool_(True), jnp.float32(0.15)))
  assert float(rewards.success(cfg, jnp.bool_(True), jnp.float32(0.15))) == 1.0


def test_batched():
  d = jnp.array([0.0, 0.5])
  np.testing.assert_allclose(rewards.reach(CFG, d), [1.0, 1 - math.tanh(0.83)], rtol=1e-6)
