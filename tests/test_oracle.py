"""The oracle's grasp timing against hand-built seas whose calm spell is known: two wave
components beating with a 60 s period are still where their envelope has its node."""

import math
import types

import jax.numpy as jnp
import numpy as np
import pytest

from dockgrasp_mjx.envs.grasp import oracle
from dockgrasp_mjx.physics import waves

END_S = 30.0
ENV = types.SimpleNamespace(
  cfg=types.SimpleNamespace(horizon=300, ctrl_dt=0.1),
  scene=types.SimpleNamespace(task_pos=np.zeros(3)),
)
CFG = oracle.OracleConfig()


def _beat(node_s: float) -> waves.WaveParams:
  """Two 0.5 m components 2 pi / 60 rad/s apart: eta = cos(w1 t) + cos(w2 t - phi) has the
  envelope |cos((dw t - phi) / 2)|, zero at t = node_s for phi = dw node_s - pi."""
  dw = 2 * math.pi / 60.0
  f = lambda *x: jnp.asarray(x, jnp.float32)
  return waves.WaveParams(
    amplitude=f(0.5, 0.5),
    omega=f(1.0, 1.0 + dw),
    wavenumber=f(0.0, 0.0),
    direction=f(0.0, 0.0),
    phase=f(0.0, -(dw * node_s - math.pi)),
    ramp_tau_s=jnp.float32(0.0),
  )


def test_calm_spell_at_the_end_starts_at_the_latest_candidate():
  # The envelope falls from its peak at t = -2 s to its node at 28 s: the shortest window is calmest.
  start = float(oracle.start_time(ENV, _beat(28.0), CFG))
  assert start == pytest.approx(END_S - min(CFG.lead_s))


def test_calm_spell_at_the_start_starts_at_the_earliest_candidate():
  # The node at 2 s and the envelope rising to its peak at 32 s: the longest window is calmest.
  start = float(oracle.start_time(ENV, _beat(2.0), CFG))
  assert start == pytest.approx(max(0.0, END_S - max(CFG.lead_s)))


def test_calm_water_starts_at_the_earliest_candidate():
  calm = _beat(28.0).replace(amplitude=jnp.zeros(2))
  assert float(oracle.start_time(ENV, calm, CFG)) == pytest.approx(END_S - max(CFG.lead_s))
  late = oracle.OracleConfig(lead_s=(40.0,))  # before the episode's start: clipped to 0
  assert float(oracle.start_time(ENV, calm, late)) == 0.0


def test_eval_oracle_flag_adds_the_oracle_beside_the_others(monkeypatch):
  from dockgrasp_mjx.cli import eval as eval_cli

  seen = {}

  def fake_report(spec, agents, args, *rest, **kw):
    seen["agents"] = [a.name for a in agents]
    return 0, None

  monkeypatch.setattr(eval_cli.report, "evaluate_and_report", fake_report)
  argv = [
    "scripted",
    "--oracle",
    "--episodes",
    "2",
    "--sea-states",
    "3",
    "--wave-model",
    "spectral",
  ]
  args = eval_cli.parse(eval_cli.commands(eval_cli.policy.Policy()), argv)
  assert eval_cli.scripted.run(args) == 0 and seen["agents"] == ["scripted", "oracle"]
  args = eval_cli.parse(eval_cli.commands(eval_cli.policy.Policy()), argv[:1] + argv[2:])
  assert eval_cli.scripted.run(args) == 0 and seen["agents"] == ["scripted"]
  args = eval_cli.parse(eval_cli.commands(eval_cli.policy.Policy()), argv + ["--no-scripted"])
  assert eval_cli.scripted.run(args) == 0 and seen["agents"] == ["oracle"]
  seen.clear()
  args = eval_cli.parse(
    eval_cli.commands(eval_cli.policy.Policy()), argv[:1] + argv[2:] + ["--no-scripted"]
  )
  assert eval_cli.scripted.run(args) == 2 and not seen  # nothing to evaluate: one-line error


def _state(t: float):
  data = types.SimpleNamespace(time=jnp.float32(t))
  return types.SimpleNamespace(pipeline_state=types.SimpleNamespace(data=data, wave=None))


def test_timed_hovers_until_the_oracles_start_then_the_inner_policy_acts(monkeypatch):
  hovers = []

  def fake_scripted(env, state, cfg, wait=None):
    hovers.append((cfg.hover_m, bool(wait)))
    return jnp.full(5, -1.0)

  monkeypatch.setattr(oracle, "start_time", lambda env, wave, cfg: jnp.float32(5.0))
  monkeypatch.setattr(oracle.scripted, "action", fake_scripted)
  timed = oracle.timed(lambda params, env, state: jnp.full(5, params))
  np.testing.assert_array_equal(timed(2.0, ENV, _state(4.9)), np.full(5, -1.0))
  np.testing.assert_array_equal(timed(2.0, ENV, _state(5.0)), np.full(5, 2.0))
  assert hovers[0] == (CFG.hover_m, True)


def test_eval_policy_oracle_timed_adds_each_policy_with_the_oracles_timing(monkeypatch):
  from dockgrasp_mjx.cli import eval as eval_cli

  seen = {}

  def fake_report(spec, agents, args, *rest, **kw):
    seen["agents"] = [(a.name, a.params is None) for a in agents]
    return 0, None

  monkeypatch.setattr(eval_cli.report, "evaluate_and_report", fake_report)
  argv = ["policy", "--checkpoint", "policies/static_sac_cpu", "--no-baseline", "--oracle-timed"]
  args = eval_cli.parse(eval_cli.commands(eval_cli.policy.Policy()), argv + ["--episodes", "2"])
  assert eval_cli.policy.run(args) == 0
  assert seen["agents"] == [("policy", False), ("policy_timed", False)]
