"""Batched evaluation episodes over sea states: success with Wilson intervals, time to grasp, lift.

A policy is a function `policy(params, env, state) -> action (5,)` for one environment (the
scripted controller ignores params; a trained actor reads `state.obs`; policies.py). Params are a
jit argument, so one compiled rollout serves every evaluation of a training run. Episodes run for a
fixed number of control steps without resets; success is read at the last step (docs/design.md §4).

Compiled rollouts are kept in a `RolloutCache` that the caller holds (and passes to every call
that should reuse them); without one, a call compiles its rollouts afresh. `evaluate.py` is the
entry point over agents and conditions; `tables.py` formats the rows.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
import typing

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, PartitionSpec as P

from dockgrasp_mjx import config
from dockgrasp_mjx.envs import registry
from dockgrasp_mjx.evaluation.policies import Policy
from dockgrasp_mjx.physics import sim as sim_lib

if typing.TYPE_CHECKING:
  from dockgrasp_mjx.evaluation.evaluate import EvalSpec

# The paper's success rates (15 trials each) at WMO sea states 0 / 1 / 2.
PAPER_SUCCESS = {0: 0.933, 1: 0.87, 2: 0.80}
# Wave models that are readings of the paper's seas (docs/design.md §6); spectral seas are ours.
PAPER_WAVE_MODELS = ("mbzirc", "regular")


def paper_success(scene: str, wave_model: str, sea_state: int) -> float | None:
  """The paper's success beside a row, where the row is one of the paper's conditions."""
  if scene != "dock" or wave_model not in PAPER_WAVE_MODELS:
    return None
  return PAPER_SUCCESS.get(sea_state)


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
  """Wilson score interval of a binomial proportion (default 95%)."""
  if n <= 0:
    raise ValueError("wilson_interval needs n >= 1 trials")
  p = successes / n
  denom = 1 + z * z / n
  centre = (p + z * z / (2 * n)) / denom
  half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
  return max(0.0, centre - half), min(1.0, centre + half)


@dataclasses.dataclass(frozen=True)
class Episodes:
  """Per-episode results of one condition.

  Attributes:
    success: (N,) bool, grasped and lifted >= 20 cm at the last step.
    time_to_grasp_s: (N,) first time the cube is held and lifted >= 1 cm (nan if never), s.
    time_to_success_s: (N,) first time the success condition holds (nan if never), s.
    final_lift_m: (N,) cube lift above its rest height at the last step, m.
    distance: (N, T) gripper-cube distance per control step, m.
    dt: control period, s.
  """

  success: np.ndarray
  time_to_grasp_s: np.ndarray
  time_to_success_s: np.ndarray
  final_lift_m: np.ndarray
  distance: np.ndarray
  dt: float


def first_time(flags: np.ndarray, dt: float) -> np.ndarray:
  """(N,) first time each row of the (N, T) `flags` holds: (step + 1) * dt, s (nan if never)."""
  hit = flags.any(axis=1)
  idx = flags.argmax(axis=1).astype(np.float64)
  return np.where(hit, (idx + 1) * dt, np.nan)


def make_rollout(env, policy: Policy, n_steps: int, n_policies: int = 0, devices=None):
  """jit(fn(params, keys (B, 2), over)) -> per-step (success, held-and-lifted, lift_m,
  distance), each (B, T).

  `over` (None or a dict) holds per-episode values (leading axis B) that replace what reset
  draws from the keys, so that one compiled rollout serves conditions that differ only in them:
    "wave": a WaveParams: every sea state of a wave model, and every mean wave direction
      (rollout_config); the state's info["sea_state"] then still names the config's code;
    "scene": a randomization.SceneDraw (support offset, cube edge, mass, friction): the env needs
      scene ranges on every scene parameter (scene_override_config), whose model then follows
      the passed values;
    "current": a hydro.CurrentParams: the env's current must vary (HullConfig.current_varies).

  With n_policies = P >= 1, `params` carry a leading axis of P policies (of one network shape)
  that all run the same B episodes in one batch of P x B environments; outputs are (P, B, T).

  devices (default: this process's, `jax.local_devices()`): with D > 1 the B episodes are split
  over them with `shard_map` (padded to a multiple of D), each device stepping its share. The
  episodes are independent, but the per-device program is compiled apart from the one-device
  one, and the physics amplifies its last-bit differences: a few contact-sensitive episodes end
  differently (64 episodes of the shipped CPU policy at mbzirc 0-2: 63/63/63 successes on one
  device, 63/62/63 on two), so rates agree within their intervals, episodes not bitwise."""
  if n_steps <= 0:
    raise ValueError(f"the episode needs >= 1 control step, got {n_steps}")
  lift_min = env.cfg.reward.lift_min_m
  devices = list(devices) if devices is not None else jax.local_devices()

  def one_step(params, state):
    state = env.step(state, policy(params, env, state))
    m = state.metrics
    return state, (
      m["success"],
      m["grasped"] * (m["lift_m"] >= lift_min),
      m["lift_m"],
      m["distance"],
    )

  # A scan over a vmapped step, not a vmap over a scan: the same numbers (bitwise on the CPU at
  # equal batch; tests/test_evaluation.py compares the two forms), and jax traces the step once
  # instead of tracing it and then batching its jaxpr (CPU trace 7.2 vs 12.0 s).
  def rollout(params, keys, over):
    over = over or {}
    check_overrides(env, over)
    if "scene" in over:
      state = jax.vmap(lambda k, s: env.reset(k, scene=s))(keys, over["scene"])
    else:
      state = jax.vmap(env.reset)(keys)
    ps = state.pipeline_state
    if "wave" in over:
      ps = ps.replace(wave=over["wave"])
    if "current" in over:
      ps = ps.replace(current=over["current"])
    state = state.replace(pipeline_state=ps)
    step = jax.vmap(one_step, in_axes=(None, 0))
    if n_policies:  # the same episodes for every policy: states (P, B, ...)
      state = jax.tree.map(lambda a: jnp.broadcast_to(a, (n_policies,) + a.shape), state)
      step = jax.vmap(step)
    _, out = jax.lax.scan(lambda s, _: step(params, s), state, None, length=n_steps)
    return tuple(jnp.moveaxis(a, 0, -1) for a in out)  # time last

  if len(devices) == 1:
    return jax.jit(rollout)
  mesh = Mesh(np.array(devices), ("b",))
  d = len(devices)
  out_spec = P(None, "b") if n_policies else P("b")

  def sharded(params, keys, over):
    b = keys.shape[0]
    idx = jnp.arange(-(-b // d) * d) % b  # pad to a multiple of the devices
    keys, over = jax.tree.map(lambda a: a[idx], (keys, over or {}))
    f = jax.shard_map(
      rollout, mesh=mesh, in_specs=(P(), P("b"), P("b")), out_specs=out_spec, check_vma=False
    )
    out = f(params, keys, over)
    return tuple(a[..., :b, :] for a in out)

  return jax.jit(sharded)


def recorded_rollout(env, policy: Policy, params, keys: jax.Array, n_steps: int, record=None):
  """The policy on a batch of episodes (keys (B, 2)) for n_steps control steps without resets,
  keeping `record(env, state) -> pytree` after every step (default: the metrics). Returns (final
  states, records with leading axes (B, T)). The step is vmapped inside a scan, as in
  make_rollout; wrap the call in jax.jit."""
  if record is None:
    record = lambda e, s: s.metrics

  def one_step(state):
    state = env.step(state, policy(params, env, state))
    return state, record(env, state)

  step = jax.vmap(one_step)
  final, rec = jax.lax.scan(lambda s, _: step(s), jax.vmap(env.reset)(keys), None, length=n_steps)
  return final, jax.tree.map(lambda a: jnp.swapaxes(a, 0, 1), rec)


OVERRIDES = ("wave", "scene", "current")


def check_overrides(env, over: dict) -> None:
  """ValueError unless `over` names only OVERRIDES and the env can take each (make_rollout)."""
  unknown = set(over) - set(OVERRIDES)
  if unknown:
    raise ValueError(f"unknown rollout overrides {sorted(unknown)}; valid: {', '.join(OVERRIDES)}")
  missing = set(config.SCENE_PARAMETERS) - set(env.cfg.sim.randomize.scene_ranges)
  if "scene" in over and missing:
    raise ValueError(
      f"a passed scene needs scene ranges on every scene parameter (missing {sorted(missing)}): "
      "build the env from scene_override_config(cfg)"
    )
  if "current" in over and not env.cfg.sim.hull.current_varies:
    raise ValueError(
      "a passed current needs a config whose current varies (hull.current_random_direction)"
    )


def scene_override_config(
  cfg: config.EnvConfig, values: dict[str, tuple[float, ...]] | None = None
) -> config.EnvConfig:
  """`cfg` with a scene range on every scene parameter, so that a rollout's passed SceneDraw sets
  its model ("scene" of make_rollout). Each range spans the fixed value (cfg's scene_params, the
  MJCF's where None) and `values[name]`: the ranges are never drawn from, they bound only what
  env.check_scene checks."""
  from dockgrasp_mjx.physics import scene_params

  fixed = scene_params.run_values(cfg.sim)
  values = values or {}
  ranges = {}
  for name in config.SCENE_PARAMETERS:
    vs = (fixed[name], *values.get(name, ()))
    ranges[config.RANGE_FIELDS[name]] = (float(min(vs)), float(max(vs)))
  r = dataclasses.replace(cfg.sim.randomize, **ranges)
  return dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, randomize=r))


def default_batch(episodes: int, batch: int | None = None, policies: int = 1) -> int:
  """Episodes per batch, for `policies` policies that each run every episode of the batch, so
  that batch x policies environments step in parallel: `batch` of them if given, else 16384 on
  an accelerator (the env's throughput still grows up to there, docs/benchmarks.md) and 64 per
  CPU device, where larger batches gain nothing and XLA:CPU (jaxlib 0.10.2) was seen to hang at
  >= 256 envs on one device. At least one episode per batch; the batches as even as that allows
  (the last one is padded to the same shape)."""
  if batch is not None and batch <= 0:
    raise ValueError(f"batch must be >= 1, got {batch}")
  cpu = jax.local_devices()[0].platform == "cpu"
  envs = batch if batch is not None else (64 * jax.local_device_count() if cpu else 16384)
  most = max(1, min(episodes, envs // max(1, policies)))
  return -(-episodes // -(-episodes // most))  # ceil(episodes / number of batches)


def run_episodes(
  env,
  policy: Policy,
  episodes: int,
  n_steps: int,
  key: jax.Array,
  batch: int | None = None,
  progress=None,
  params=None,
  n_policies: int = 0,
  cache: RolloutCache | None = None,
) -> Episodes | list[Episodes]:
  """Runs `episodes` episodes of `n_steps` control steps in batches of `batch` environments
  (n_policies >= 1: params stacked along a first axis, one Episodes per policy). The rollout is
  taken from `cache` (None: compiled for this call)."""
  if episodes <= 0:
    raise ValueError(f"episodes must be >= 1, got {episodes}")
  keys = jax.random.split(key, episodes)
  return run_keys(env, policy, keys, None, n_steps, batch, progress, params, n_policies, cache)


class RolloutCache:
  """Compiled rollouts of one caller, one per (env config, policy function, control steps,
  policies side by side): a condition met again through the same cache runs without tracing or
  compiling. Hold one across evaluations that repeat conditions (a benchmark's repeats, tests)."""

  def __init__(self):
    self._rollouts: dict = {}

  def rollout(self, env, policy: Policy, n_steps: int, n_policies: int = 0):
    """`make_rollout(env, policy, n_steps, n_policies)`, built on first use."""
    key = (env.cfg, policy, n_steps, n_policies)
    if key not in self._rollouts:
      self._rollouts[key] = make_rollout(env, policy, n_steps, n_policies)
    return self._rollouts[key]

  def __len__(self) -> int:
    return len(self._rollouts)


def run_keys(
  env,
  policy,
  keys,
  over,
  n_steps,
  batch,
  progress,
  params,
  n_policies: int = 0,
  cache: RolloutCache | None = None,
  prefixes: tuple[int, ...] = (),
  on_prefix=None,
) -> Episodes | list[Episodes]:
  """The episodes of `keys` (with make_rollout's per-episode `over`, if given) in batches; `on_prefix(p, episodes)` is called
  with the Episodes of the first p episodes as soon as they are done, for each p of `prefixes`."""
  n = keys.shape[0]
  batch = default_batch(n, batch, max(1, n_policies))
  cache = cache if cache is not None else RolloutCache()  # (an empty cache is falsy)
  rollout = cache.rollout(env, policy, n_steps, n_policies)
  keys, over = jax.device_get((keys, over))  # batches cut on the host: no eager gathers to compile
  dt = env.cfg.ctrl_dt
  pending = sorted(prefixes)
  outs = []
  for start in range(0, n, batch):
    idx = np.arange(start, start + batch) % n  # pad the last batch to keep one compiled shape
    w = None if over is None else jax.tree.map(lambda a: a[idx], over)  # noqa: B023 (used at once)
    o = jax.device_get(rollout(params, keys[idx], w))
    m = min(batch, n - start)
    outs.append([np.asarray(a)[..., :m, :] for a in o])
    if progress is not None:
      progress(m * max(1, n_policies))
    while on_prefix is not None and pending and pending[0] <= start + m:
      p = pending.pop(0)
      arrays = [np.concatenate([o[i] for o in outs], axis=-2)[..., :p, :] for i in range(4)]
      on_prefix(p, _to_episodes(arrays, dt, n_policies))
  arrays = [np.concatenate([o[i] for o in outs], axis=-2) for i in range(4)]
  return _to_episodes(arrays, dt, n_policies)


def _to_episodes(arrays, dt: float, n_policies: int) -> Episodes | list[Episodes]:
  if n_policies:
    return [_episodes(*(a[p] for a in arrays), dt) for p in range(n_policies)]
  return _episodes(*arrays, dt)


def _episodes(succ, grasp, lift, dist, dt) -> Episodes:
  return Episodes(
    success=succ[:, -1] > 0.5,
    time_to_grasp_s=first_time(grasp > 0.5, dt),
    time_to_success_s=first_time(succ > 0.5, dt),
    final_lift_m=lift[:, -1],
    distance=dist,
    dt=dt,
  )


def slice_episodes(ep: Episodes, sl: slice) -> Episodes:
  """The episodes `sl` of `ep` (each per-episode array sliced, dt kept)."""
  return Episodes(
    success=ep.success[sl],
    time_to_grasp_s=ep.time_to_grasp_s[sl],
    time_to_success_s=ep.time_to_success_s[sl],
    final_lift_m=ep.final_lift_m[sl],
    distance=ep.distance[sl],
    dt=ep.dt,
  )


def _split_sea_states(ep: Episodes, sea_states, episodes: int) -> dict[int, Episodes]:
  return {
    ss: slice_episodes(ep, slice(i * episodes, (i + 1) * episodes))
    for i, ss in enumerate(sea_states)
  }


@functools.partial(jax.jit, static_argnums=(0, 2, 3))
def draw_episodes(wave_cfgs: tuple, keys: jax.Array, episodes: int, reset_keys):
  """(episode keys, waves) of every sea state, concatenated: sea state i's `episodes` keys split
  from keys[i] and the waves its reset would draw from each (`reset_keys`: the env spec's; the configs have no
  sea-state randomisation). One program (eager, its ~30 small ops were each compiled as a program
  of their own)."""
  ep_keys, wave_list = [], []
  for w, key in zip(wave_cfgs, keys):
    k = jax.random.split(key, episodes)
    k_wave = jax.vmap(lambda kk: reset_keys(kk)[1])(k)
    wave_list.append(jax.vmap(functools.partial(sim_lib.sample_waves, w))(k_wave))
    ep_keys.append(k)
  return jnp.concatenate(ep_keys), jax.tree.map(lambda *a: jnp.concatenate(a), *wave_list)


def rollout_config(cfg: config.EnvConfig) -> config.EnvConfig:
  """The config that `run_sea_states` compiles its rollout for: `cfg` with the mean wave direction
  at 0 and no random direction. The rollout's waves are drawn outside it (from `cfg`'s waves) and
  passed in, replacing the ones its reset draws, so the direction only enters those arguments:
  conditions that differ only in the wave direction share one compiled rollout in a
  RolloutCache (the robustness table's wave-direction cells)."""
  w = cfg.sim.waves
  if w.mean_direction_rad == 0.0 and not w.random_direction:
    return cfg
  waves_cfg = dataclasses.replace(w, mean_direction_rad=0.0, random_direction=False)
  return dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, waves=waves_cfg))


def episode_keys(spec: EvalSpec) -> tuple[jax.Array, dict[int, jax.Array]]:
  """The keys of an evaluation's episodes, the same for every agent: (the static scene's
  fold_in(key, 100), {ss: fold_in(key, ss)} of the dock's sea states), key = PRNGKey(spec.seed)."""
  key = jax.random.PRNGKey(spec.seed)
  return jax.random.fold_in(key, 100), {ss: jax.random.fold_in(key, ss) for ss in spec.sea_states}


def run_sea_states(
  spec: EvalSpec,
  policy: Policy,
  keys: dict | None = None,
  *,
  params=None,
  n_policies: int = 0,
  progress=None,
  cache: RolloutCache | None = None,
  on_sea_state=None,
) -> dict[int, Episodes] | list[dict[int, Episodes]]:
  """Dock episodes of `spec.env` at each of spec.sea_states of spec.wave_model (spec.episodes of
  spec.seconds each, in batches of spec.batch) in one compiled rollout.

  `keys[ss]` is the key of sea state ss (None: episode_keys(spec)'s); each episode's cube and
  waves are those that `run_episodes` with that key would draw (the waves are drawn per sea state
  and passed in). n_policies >= 1: params stacked along a first axis, all run the same episodes;
  one dict per policy. `on_sea_state(ss, episodes)`, if given, gets each sea state's Episodes (a
  list of P with n_policies) as soon as its episodes are done.
  """
  episodes = spec.episodes
  if episodes <= 0:
    raise ValueError(f"episodes must be >= 1, got {episodes}")
  keys = episode_keys(spec)[1] if keys is None else keys
  sea_states = tuple(spec.sea_states)
  cfgs = {ss: sea_state_env(spec.env, ss, spec.wave_model, spec.seconds) for ss in sea_states}
  env_spec = registry.of(spec.env)
  env = env_spec.make(rollout_config(cfgs[sea_states[0]]))
  ep_keys, wave = draw_episodes(
    tuple(cfgs[ss].sim.waves for ss in sea_states),
    jnp.stack([keys[ss] for ss in sea_states]),
    episodes,
    env_spec.reset_keys,
  )

  def done(p, ep):  # the first p episodes: sea state p // episodes - 1 is complete
    i = p // episodes - 1
    sl = slice(i * episodes, p)
    on_sea_state(
      sea_states[i], [slice_episodes(e, sl) for e in ep] if n_policies else slice_episodes(ep, sl)
    )

  ep = run_keys(
    env,
    policy,
    ep_keys,
    {"wave": wave},
    cfgs[sea_states[0]].horizon,
    spec.batch,
    progress,
    params,
    n_policies,
    cache,
    prefixes=tuple(episodes * (i + 1) for i in range(len(sea_states))),
    on_prefix=None if on_sea_state is None else done,
  )
  if n_policies:
    return [_split_sea_states(e, sea_states, episodes) for e in ep]
  return _split_sea_states(ep, sea_states, episodes)


def condition_rows(
  spec: EvalSpec,
  policy: Policy,
  params=None,
  extra: dict | None = None,
  *,
  progress=None,
  cache: RolloutCache | None = None,
  on_condition=None,
) -> tuple[list[dict], dict[int, Episodes]]:
  """Summary rows of one agent on the spec's conditions: the static scene (training horizon; key
  fold_in(key, 100)) if spec.static, then the dock at each sea state (key fold_in(key, ss)) in
  one compiled rollout (episode_keys). Every row gets `extra`'s items; `on_condition([row])` gets
  each row as soon as its condition is done (a dock row's wall_s_all_sea_states is None until all
  sea states are). Also returns the dock Episodes per sea state."""
  return _condition_rows(spec, policy, params, 0, [extra or {}], progress, cache, on_condition)[0]


def condition_rows_many(
  spec: EvalSpec,
  policy: Policy,
  params_list: list,
  extras: list[dict] | None = None,
  *,
  progress=None,
  cache: RolloutCache | None = None,
  on_condition=None,
) -> list[tuple[list[dict], dict]]:
  """condition_rows of several agents of one network shape (`policy`, one params each) on the
  same episodes, all in one batch: P policies x the episodes step together (fewer, larger
  batches than one agent at a time; the rows' wall_s is then the batch's, shared). One (rows,
  Episodes per sea state) per agent, in the order of `params_list`; `on_condition(rows)` gets
  each condition's P rows as soon as it is done."""
  extras = extras or [{} for _ in params_list]
  if len(extras) != len(params_list):
    raise ValueError(f"{len(params_list)} policies but {len(extras)} extras")
  stacked = jax.tree.map(lambda *a: jnp.stack(a), *params_list)
  return _condition_rows(
    spec, policy, stacked, len(params_list), extras, progress, cache, on_condition
  )


def _condition_rows(spec, policy, params, n_policies, extras, progress, cache, on_condition):
  base = spec.env
  many = n_policies > 0
  cache = cache if cache is not None else RolloutCache()
  rows = [[] for _ in extras]
  shared = {"policies_in_batch": n_policies} if many else {}
  static_key, keys = episode_keys(spec)

  def add(new: list[dict]) -> None:
    for r, row in zip(rows, new):
      r.append(row)
    if on_condition is not None:
      on_condition(new)

  if spec.static:
    cfg = sea_state_env(base, 0, spec.wave_model, base.horizon * base.ctrl_dt, kind="static")
    t1 = time.time()
    ep = run_episodes(
      registry.make(cfg),
      policy,
      spec.episodes,
      cfg.horizon,
      static_key,
      batch=spec.batch,
      progress=progress,
      params=params,
      n_policies=n_policies,
      cache=cache,
    )
    wall = time.time() - t1
    add(
      [
        {
          **x,
          "scene": "static",
          "sea_state": 0,
          "wave_model": "none",
          "seconds": cfg.horizon * cfg.ctrl_dt,
          "wall_s": wall,
          **shared,
          **summarize(e),
        }
        for e, x in zip(ep if many else [ep], extras)
      ]
    )
  if not spec.sea_states:  # the static scene alone
    return [(r, {}) for r in rows]
  dock = []

  def sea_state_done(ss, ep):
    new = [
      {
        **x,
        "scene": "dock",
        "sea_state": ss,
        "wave_model": spec.wave_model,
        "seconds": spec.seconds,
        "wall_s_all_sea_states": None,  # set once every sea state is done
        **shared,
        **summarize(e),
      }
      for e, x in zip(ep if many else [ep], extras)
    ]
    dock.extend(new)
    add(new)

  t1 = time.time()
  eps = run_sea_states(
    spec,
    policy,
    keys,
    params=params,
    n_policies=n_policies,
    progress=progress,
    cache=cache,
    on_sea_state=sea_state_done,
  )
  wall_dock = time.time() - t1
  for row in dock:
    row["wall_s_all_sea_states"] = wall_dock
  return list(zip(rows, eps if many else [eps]))


def summarize(ep: Episodes) -> dict:
  """Success rate with its 95% Wilson interval, time-to-grasp median/IQR, final lift."""
  n = int(ep.success.size)
  k = int(ep.success.sum())
  lo, hi = wilson_interval(k, n)
  t = ep.time_to_grasp_s[np.isfinite(ep.time_to_grasp_s)]
  q = np.percentile(t, [25, 50, 75]) if t.size else [math.nan] * 3
  return {
    "episodes": n,
    "successes": k,
    "success_rate": k / n,
    "success_ci95": [lo, hi],
    "time_to_grasp_median_s": float(q[1]),
    "time_to_grasp_iqr_s": [float(q[0]), float(q[2])],
    "grasped_fraction": float(t.size / n),
    # The paper's test criterion (§4.2): grasped and lifted >= 20 cm at some time within the
    # episode; `success_rate` above is the stricter one of docs/design.md §4 (still so at the episode's end).
    "success_within_rate": float(np.isfinite(ep.time_to_success_s).mean()),
    "final_lift_median_m": float(np.median(ep.final_lift_m)),
  }


def check_seconds(seconds: float, ctrl_dt: float) -> int:
  """The control steps of an episode of `seconds` (rounded to the nearest); ValueError naming
  --seconds unless that is at least one (seconds of at least about one control period, ctrl_dt)."""
  if not (math.isfinite(seconds) and seconds > 0):
    raise ValueError(f"--seconds must be a finite number > 0, got {seconds}")
  steps = int(round(seconds / ctrl_dt))
  if steps < 1:
    raise ValueError(
      f"--seconds {seconds:g} is shorter than one control period ({ctrl_dt:g} s, the env's "
      f"ctrl_dt): an episode of 0 control steps; give at least --seconds {ctrl_dt:g}"
    )
  return steps


def sea_state_env(
  base: config.EnvConfig, sea_state: int, wave_model: str, seconds: float, kind: str = "dock"
) -> config.EnvConfig:
  """The base config moved to its environment's scene of `kind` ("dock": at sea, "static": the
  calm-water training scene; EnvSpec.scenes) at the given sea state with a horizon of `seconds`.

  Randomisation (a wave-aware training config's SimConfig.randomize) is turned off: the condition
  is this sea state and the base's HullConfig current."""
  horizon = check_seconds(seconds, base.ctrl_dt)
  waves_cfg = dataclasses.replace(base.sim.waves, model=wave_model, sea_state=sea_state)
  scene = registry.of(base).scenes[kind]
  sim_cfg = dataclasses.replace(
    base.sim, scene=scene, waves=waves_cfg, randomize=config.RandomizationConfig()
  )
  cfg = dataclasses.replace(base, sim=sim_cfg, horizon=horizon)
  cfg.validate()
  return cfg
