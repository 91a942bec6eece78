"""Config has one owner: presets from one registry, stored configs round-trip through config.py
(older ones through its one shim), solver overrides reach the model, and the command line
validates before it writes anything."""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
import re
import subprocess
import sys

import numpy as np
import pytest

from dockgrasp_mjx import config, presets

REPO = pathlib.Path(__file__).resolve().parents[1]
DATA = pathlib.Path(__file__).resolve().parent / "data"


def test_configs_stored_by_version_0_1_load_as_the_presets_of_their_names():
  """tests/data/presets_0.1.json: `dataclasses.asdict` of every preset as version 0.1 defined it
  (with EnvConfig.cube_half_size_m, since read from cube.xml). The shim drops that field, and the
  loader shim for removed names (presets.legacy_train_preset) gives back the same configs under
  the old names (the `cpu` and `fast` scales of then are the `cpu64` and `fast2048` of 0.7.0-0.9;
  the cpu_waves_* and fast_waves* names are aliases of them; the buoyancy points, 2 then for every
  wave model, are the wave model's own since 0.8.0: None in the presets)."""
  old = json.loads((DATA / "presets_0.1.json").read_text())
  assert len(old) == 11
  for name, d in old.items():
    assert d["env"]["cube_half_size_m"] == 0.05
    assert d["env"]["sim"]["hull"]["buoyancy_samples"] == 2
    d["env"]["sim"]["hull"]["buoyancy_samples"] = None
    now = {"cpu": "cpu64", "fast": "fast2048"}.get(name, name)
    assert config.from_dict(config.TrainConfig, d) == presets.legacy_train_preset(now), name
  with pytest.raises(ValueError, match="cpu_waves_mbzirc names its conditions"):
    presets.legacy_train_preset("cpu_waves_mbzirc", "static")


def test_stored_policies_of_removed_preset_names_load():
  """The shipped runs whose recorded command names a removed preset: their config.json loads
  (config.load_run) and equals what that command parses to with the removed name spelled as now
  (presets.replacement_flags; its other flags as they were), but for two fields that were not the
  command's: num_groups, filled in by the trainer (2: the 2-core CPU's devices), and the buoyancy
  points, 2 for every wave model before 0.8.0 (None since: the wave model's own)."""
  import shlex

  from dockgrasp_mjx.cli import train

  removed = (*presets.LEGACY_SCALES, *presets.LEGACY_ALIASES)
  found = 0
  for path in sorted((REPO / "policies").glob("**/config.json")):
    argv = shlex.split(json.loads(path.read_text())["command"])
    argv = argv[argv.index("--preset") :]
    name, rest, conditions = argv[1], argv[2:], None
    if name not in removed:
      continue
    found += 1
    if "--task" in rest:  # the stored command's spelling of the conditions
      k = rest.index("--task")
      conditions, rest = rest[k + 1], rest[:k] + rest[k + 2 :]
    cfg, _ = config.load_run(path.parent)
    now = train.config_of(presets.replacement_flags(name, conditions) + rest)
    assert now.num_groups is None and cfg.num_groups in (None, 2), path
    assert now.env.sim.hull.buoyancy_samples is None, path
    assert cfg.env.sim.hull.buoyancy_samples in (None, 2), path
    hull = dataclasses.replace(now.env.sim.hull, buoyancy_samples=cfg.env.sim.hull.buoyancy_samples)
    now = dataclasses.replace(
      now,
      num_groups=cfg.num_groups,
      env=dataclasses.replace(now.env, sim=dataclasses.replace(now.env.sim, hull=hull)),
    )
    assert now == cfg, path
  assert found == 12  # wave_imu, wave_sac, wave_sac_mixed, wave_sac_spectral (cpu) x 3 seeds


def test_presets_compose_a_scale_with_conditions_from_one_registry():
  assert presets.resolve("cpu", "waves_mbzirc") == ("cpu", "waves_mbzirc")
  fw = presets.train_preset("fast", "waves_spectral")
  assert fw.curriculum_env_steps == presets.SCALES["fast"].curriculum_env_steps == 512_000
  assert fw.env.sim.randomize.sea_states == (0, 1, 2, 3, 4) and fw.num_envs == 256
  assert presets.train_preset("smoke", "waves_mbzirc_30s").env.horizon == 300
  assert presets.train_preset("smoke").env.horizon == 10
  text = presets.help_text()
  for name in (*presets.SCALES, *presets.CONDITIONS):
    assert name in text
  for name in (*presets.LEGACY_SCALES, *presets.LEGACY_ALIASES):
    assert not re.search(rf"\b{name}\b", text), name
  for scale in presets.SCALES:
    for conditions in presets.CONDITIONS:
      presets.train_preset(scale, conditions).validate()
  with pytest.raises(ValueError, match="unknown preset 'nope'; scales: paper, fast, cpu, smoke$"):
    presets.resolve("nope")
  with pytest.raises(ValueError, match="unknown preset 'cpu64'"):
    presets.resolve("cpu64")
  with pytest.raises(ValueError, match="unknown conditions 'calm'"):
    presets.resolve("cpu", "calm")


def test_each_removed_preset_spelled_now_parses_to_its_old_config():
  """presets.replacement_flags: the current --preset / --conditions and flags of a removed name, parsed as
  `dockgrasp train` parses them, give the TrainConfig the name gave before 0.10 (the loader shim,
  checked against version 0.1's stored configs above), in all conditions of a legacy scale."""
  from dockgrasp_mjx.cli import train

  assert (
    presets.replacement_flags("cpu64")
    == (
      "--preset cpu --num-envs 64 --replay-size 200000 --updates-per-step 16 --target-success 0.93 "
      "--max-wall-s 840.0 --checkpoint-every 10"
    ).split()
  )
  assert (
    presets.replacement_flags("fast2048")
    == (
      "--preset fast --num-envs 2048 --replay-size 2000000 --updates-per-step 16 --eval-envs 1024 "
      "--target-success 0.93"
    ).split()
  )
  for name in presets.LEGACY_SCALES:
    for conditions in presets.CONDITIONS:
      flags = presets.replacement_flags(name, conditions)
      assert train.config_of(flags) == presets.legacy_train_preset(name, conditions), name
  for name, (scale, conditions) in presets.LEGACY_ALIASES.items():
    flags = presets.replacement_flags(name)
    assert flags == presets.replacement_flags(scale, conditions)
    assert train.config_of(flags) == presets.legacy_train_preset(name), name
  cw = presets.legacy_train_preset("cpu_waves_mbzirc_30s")
  assert cw.num_envs == 64 and cw.updates_per_step == 16 and cw.env.horizon == 300
  assert presets.legacy_train_preset("fast_waves").curriculum_env_steps == 4_000_000


def test_removed_names_are_refused_with_their_current_spelling(capsys):
  """cli/removed.py: each removed preset (train, sweep) and eval flag gets one `error: ...` line
  naming its replacement, exit 2, before anything is parsed or written."""
  from dockgrasp_mjx import cli
  from dockgrasp_mjx.cli import removed

  assert set(removed.REMOVED) == {
    *(f"--preset {n}" for n in (*presets.LEGACY_SCALES, *presets.LEGACY_ALIASES)),
    "--current",
    "--current-drift-rad",
    "--current-period-s",
    "--current-random-direction",
    "--buoyancy-samples",
    "--task",
  }
  cases = [
    (
      ["train", "--preset", "fast_waves"],
      "--preset fast_waves",
      "--preset fast --conditions waves_spectral",
    ),
    (
      ["sweep", "--preset=cpu_waves_mixed_30s"],
      "--preset cpu_waves_mixed_30s",
      "--conditions waves_mixed_30s",
    ),
    (
      ["train", "--preset", "cpu64", "--task", "waves_imu_30s"],
      "--preset cpu64",
      " ".join(presets.replacement_flags("cpu64", "waves_imu_30s")),
    ),
    (
      ["train", "--preset", "fast2048"],
      "--preset fast2048",
      " ".join(presets.replacement_flags("fast2048")),
    ),
    (["eval", "policy", "--current", "0.5"], "--current", "--hull.current-speed"),
    (
      ["eval", "scripted", "--current-drift-rad=0.3"],
      "--current-drift-rad",
      "--hull.current-direction-drift-rad",
    ),
    (
      ["eval", "policy", "--buoyancy-samples", "8"],
      "--buoyancy-samples",
      "--hull.buoyancy-samples",
    ),
  ]
  cases += [
    (["train", "--task", "waves_mbzirc"], "--task", "--conditions waves_mbzirc"),
    (["sweep", "--preset", "cpu", "--task=static"], "--task", "--conditions static"),
  ]
  for argv, spelling, replacement in cases:
    assert cli.main(argv) == 2, argv
    err = capsys.readouterr().err
    version = "0.11" if spelling == "--task" else "0.10"
    assert err.count("\n") == 1 and err.startswith(
      f"error: {spelling} was removed in {version}; use "
    ), err
    assert replacement in err, (argv, err)
  for spelling, replacement in removed.REMOVED.items():
    version = removed.REMOVED_IN[spelling]
    assert version in ("0.10", "0.11"), spelling
    assert (
      removed.message(spelling, replacement)
      == f"{spelling} was removed in {version}; use {replacement}"
    )
  removed.check(["policy", "--hull.current-speed", "0.5"], "eval")  # the current spellings pass
  removed.check(["--preset", "cpu", "--conditions", "waves_imu_30s"], "train")


def test_stored_config_with_unknown_fields_is_refused_by_name():
  d = dataclasses.asdict(presets.train_preset("smoke"))
  d["sac"]["momentum"] = 0.9
  with pytest.raises(ValueError, match=r"stored SACConfig has unknown fields \['momentum'\]"):
    config.from_dict(config.TrainConfig, d)


def test_sweep_members_and_their_validation():
  sac = config.SACConfig()
  sw = config.SweepConfig(seeds=(0, 1), learning_rates=(1e-4, 3e-4))
  assert sw.members(sac) == [
    (1e-4, 0.98, 0.005, 0),
    (1e-4, 0.98, 0.005, 1),
    (3e-4, 0.98, 0.005, 0),
    (3e-4, 0.98, 0.005, 1),
  ]
  assert config.from_dict(config.SweepConfig, json.loads(json.dumps(dataclasses.asdict(sw)))) == sw
  with pytest.raises(ValueError, match="gamma must be in"):
    config.SweepConfig(gammas=(1.5,)).validate(sac)
  with pytest.raises(ValueError, match="sweep.seeds has repeats"):
    config.SweepConfig(seeds=(1, 1)).validate(sac)


def test_solver_overrides_reach_the_model_and_bad_ones_name_the_fix():
  from dockgrasp_mjx.physics import sim as sim_lib

  base = sim_lib.Sim(config.SimConfig(scene="static"))
  assert (base.m.opt.iterations, base.m.opt.ls_iterations) == (8, 4)  # assets/mjcf/common.xml
  solver = config.SolverConfig(iterations=5, ls_iterations=3, tolerance=1e-6)
  s = sim_lib.Sim(config.SimConfig(scene="static", solver=solver))
  assert (s.m.opt.iterations, s.m.opt.ls_iterations, s.m.opt.tolerance) == (5, 3, 1e-6)
  assert (int(s.mx.opt.iterations), int(s.mx.opt.ls_iterations)) == (5, 3)
  with pytest.raises(ValueError, match="solver.iterations must be an integer >= 1"):
    config.SolverConfig(iterations=0).validate()


def test_cone_and_grip_impedance_reach_the_gripper_pairs_only():
  import mujoco

  from dockgrasp_mjx.physics import scene_params, sim as sim_lib

  solver = config.SolverConfig(cone="pyramidal", grip_solimp=(0.99, 0.999, 0.002))
  s = sim_lib.Sim(config.SimConfig(scene="static", solver=solver))
  base = scene_params.load("static").m
  assert s.m.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL and int(s.mx.opt.cone) == int(s.m.opt.cone)
  assert base.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC  # the loaded scene is not touched
  for i in range(base.npair):
    name = mujoco.mj_id2name(base, mujoco.mjtObj.mjOBJ_PAIR, i)
    want = (
      (0.99, 0.999, 0.002) if name in scene_params.CUBE_GRIPPER_PAIRS else base.pair_solimp[i, :3]
    )
    assert s.m.pair_solimp[i, :3].tolist() == pytest.approx(list(want)), name
    assert s.m.pair_solimp[i, 3:].tolist() == base.pair_solimp[i, 3:].tolist()
  assert float(s.mx.pair_solimp[0, 0]) == pytest.approx(float(s.m.pair_solimp[0, 0]))
  with pytest.raises(ValueError, match="solver.cone must be one of pyramidal, elliptic"):
    config.SolverConfig(cone="cubic").validate()
  with pytest.raises(ValueError, match="e.g. 0.95 0.99 0.001"):
    config.SolverConfig(grip_solimp=(0.99, 1.5, 0.001)).validate()


def test_solver_warmstart_impratio_and_grip_friction_rows_reach_the_model():
  import mujoco

  from dockgrasp_mjx.physics import scene_params, sim as sim_lib

  solver = config.SolverConfig(
    solver="cg",
    warmstart=True,
    impratio=2.0,
    grip_solref=(0.02, 1.0),
    grip_solreffriction=(-1e4, -400.0),
  )
  s = sim_lib.Sim(config.SimConfig(scene="static", solver=solver))
  base = scene_params.load("static").m
  bit = int(mujoco.mjtDisableBit.mjDSBL_WARMSTART)
  assert s.m.opt.solver == mujoco.mjtSolver.mjSOL_CG and int(s.mx.opt.solver) == int(s.m.opt.solver)
  assert not s.m.opt.disableflags & bit and not int(s.mx.opt.disableflags) & bit
  assert base.opt.disableflags & bit  # the scenes' cold start; the loaded scene is not touched
  assert float(s.mx.opt.impratio) == pytest.approx(2.0)
  for i in range(base.npair):
    name = mujoco.mj_id2name(base, mujoco.mjtObj.mjOBJ_PAIR, i)
    grip = name in scene_params.CUBE_GRIPPER_PAIRS
    want_ref = (0.02, 1.0) if grip else tuple(base.pair_solref[i])
    want_fri = (-1e4, -400.0) if grip else tuple(base.pair_solreffriction[i])
    assert tuple(s.m.pair_solref[i]) == pytest.approx(want_ref), name
    assert tuple(np.asarray(s.mx.pair_solreffriction[i])) == pytest.approx(want_fri), name
  on = sim_lib.Sim(config.SimConfig(scene="static", solver=config.SolverConfig(warmstart=True)))
  assert not on.m.opt.disableflags & bit
  with pytest.raises(ValueError, match="solver.solver must be one of newton, cg"):
    config.SolverConfig(solver="pgs").validate()
  with pytest.raises(ValueError, match="e.g. -10000 -400"):
    config.SolverConfig(grip_solreffriction=(float("nan"), 1.0)).validate()
  with pytest.raises(ValueError, match="solver.impratio must be a finite number > 0"):
    config.SolverConfig(impratio=0.0).validate()


def _train(*args, cwd=REPO):
  env = dict(os.environ, JAX_PLATFORMS="cpu")
  return subprocess.run(
    [sys.executable, str(REPO / "train.py"), *args],
    cwd=cwd,
    env=env,
    capture_output=True,
    text=True,
    timeout=300,
  )


def test_a_rejected_flag_writes_nothing(tmp_path):
  out = tmp_path / "runs" / "smoke"
  r = _train("--preset", "smoke", "--num-envs", "-4", "--out", str(out))
  assert r.returncode == 2
  errors = [ln for ln in r.stderr.splitlines() if ln.startswith("error:")]
  assert errors == ["error: --num-envs (-4) must be a positive multiple of --num-groups (1)"]
  assert not out.exists() and not (tmp_path / "runs").exists()


def test_resume_changes_only_the_limits(tmp_path):
  run = tmp_path / "run"
  run.mkdir()
  cfg = presets.train_preset("smoke")
  (run / "config.json").write_text(json.dumps({"config": dataclasses.asdict(cfg)}))
  before = (run / "config.json").read_text()
  r = _train("--resume", str(run), "--num-envs", "16")
  assert r.returncode == 2
  assert (
    "only --max-env-steps, --max-wall-s, --target-success may change, not --num-envs" in r.stderr
  )
  assert (run / "config.json").read_text() == before
  r = _train("--resume", str(tmp_path / "nowhere"))
  assert r.returncode == 2 and "is not a training run (no config.json)" in r.stderr


def test_help_shows_the_chosen_preset_the_registry_and_the_sweep_command():
  r = _train("--preset", "cpu", "--conditions", "waves_mbzirc", "--help")
  assert r.returncode == 0, r.stderr[-2000:]
  text = " ".join(r.stdout.split())
  assert "The defaults shown are those of --preset cpu --conditions waves_mbzirc" in text
  assert "dockgrasp sweep" in text
  for name in (*presets.SCALES, *presets.CONDITIONS):
    assert name in text
  for name in (*presets.LEGACY_SCALES, *presets.LEGACY_ALIASES):  # removed in 0.10
    assert not re.search(rf"\b{name}\b", text), name
  flag = re.search(
    r"--num-envs INT[ │]+parallel environments \(global, over all devices\)[ │]+\(default: (\d+)\)",
    text,
  )
  assert flag and flag.group(1) == "256"  # the cpu scale's, not the paper's 4096
