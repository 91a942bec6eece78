"""The environment registry: names, plug-ins, errors, and that the package reaches the grasp env
only through it."""

import dataclasses
import pathlib
import re

import pytest

from dockgrasp_mjx import config
from dockgrasp_mjx.envs import registry

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / "dockgrasp_mjx"


def test_builtin_grasp_spec():
  spec = registry.get("grasp")
  assert spec.name == "grasp" == registry.DEFAULT == config.EnvConfig().name
  assert "grasp" in registry.names()
  assert spec.scenes == {"static": "static", "dock": "dock"}
  cfg = config.EnvConfig()
  assert spec.observation_size(cfg) == 30 and spec.action_size == 5
  wide = dataclasses.replace(cfg, obs_hull_velocity=True)
  assert spec.observation_size(wide) == 48
  assert sorted(spec.baselines) == ["oracle", "scripted"]
  assert registry.of(cfg) is spec


def test_make_builds_the_env_of_the_config():
  cfg = config.EnvConfig()
  env = registry.make(cfg)
  assert env.observation_size == registry.of(cfg).observation_size(cfg)
  assert env.action_size == registry.of(cfg).action_size
  assert env.cfg is cfg


def test_unknown_name_lists_the_registered_ones():
  with pytest.raises(ValueError, match=r"unknown environment 'nope'; registered: grasp"):
    registry.get("nope")
  with pytest.raises(ValueError, match="unknown environment"):
    registry.of(dataclasses.replace(config.EnvConfig(), name="nope"))


def test_unknown_baseline_names_those_it_has():
  with pytest.raises(ValueError, match=r"no 'teleop' baseline \(it has: scripted, oracle\)"):
    registry.get("grasp").baseline("teleop")


def test_a_plugin_registers_and_is_found():
  grasp = registry.get("grasp")
  plug = dataclasses.replace(grasp, name="grasp_plugin_test", summary="a test plug-in")
  try:
    assert registry.register(plug) is plug
    assert registry.get("grasp_plugin_test") is plug
    assert "grasp_plugin_test" in registry.names()
    assert registry.register(plug) is plug  # the same spec again: no-op
    with pytest.raises(ValueError, match="already registered"):
      registry.register(dataclasses.replace(plug, summary="another"))
  finally:
    registry.unregister("grasp_plugin_test")
  assert "grasp_plugin_test" not in registry.names()
  with pytest.raises(ValueError, match="built-in environment"):
    registry.register(dataclasses.replace(grasp, summary="shadowing"))


def test_no_module_outside_the_env_package_names_its_class():
  """run/, evaluation/, studies/, checkpoints and the CLI reach the grasp env through the
  registry: only envs/grasp/ (its module and its registration) and the module defining it name
  DockGraspEnv."""
  allowed = {"envs/grasp", "envs/stow"}  # the stow task extends the grasp env
  named = sorted(
    str(p.relative_to(PACKAGE))
    for p in PACKAGE.rglob("*.py")
    if re.search(r"\bDockGraspEnv\b", p.read_text())
    and not any(str(p.relative_to(PACKAGE)).startswith(a) for a in allowed)
  )
  assert named == []


def test_train_cli_env_flag():
  from dockgrasp_mjx.cli import train

  assert train.config_of(["--preset", "smoke", "--env", "grasp"]).env.name == "grasp"
  assert train.config_of(["--preset", "smoke"]).env.name == "grasp"
  # --env.FIELD flags still reach the env's config
  cfg = train.config_of(["--preset", "smoke", "--env", "grasp", "--env.beta", "0.25"])
  assert cfg.env.beta == 0.25 and cfg.env.name == "grasp"
  with pytest.raises(ValueError, match="unknown environment 'nope'"):
    train.config_of(["--preset", "smoke", "--env", "nope"])


def test_envs_command_lists_every_environment(capsys):
  from dockgrasp_mjx import cli

  assert cli.main(["envs"]) == 0
  out = capsys.readouterr().out
  assert out.startswith("grasp (default): ")
  assert "observation 30, action 5; baselines: scripted, oracle" in out
  assert cli.main(["envs", "extra"]) == 2
  assert "takes no arguments" in capsys.readouterr().err


def test_eval_scripted_refuses_an_unknown_env(capsys):
  from dockgrasp_mjx import cli

  assert cli.main(["eval", "scripted", "--env", "nope", "--episodes", "1"]) == 2
  err = capsys.readouterr().err.strip().splitlines()
  assert err[-1].startswith("error: unknown environment 'nope'; registered: grasp")


def test_agent_registry_and_the_train_flag():
  from dockgrasp_mjx.agents import registry as agents
  from dockgrasp_mjx.agents.sac import trainer
  from dockgrasp_mjx.cli import train

  spec = agents.get("sac")
  assert spec.trainer is trainer.Trainer and agents.DEFAULT == "sac" == config.TrainConfig().agent
  assert agents.of(train.config_of(["--preset", "smoke", "--agent", "sac"])) is spec
  with pytest.raises(ValueError, match=r"unknown agent 'ppo'; registered: sac"):
    agents.get("ppo")


def test_train_refuses_an_unknown_agent_in_one_line(capsys, tmp_path):
  from dockgrasp_mjx import cli

  code = cli.main(["train", "--preset", "smoke", "--agent", "ppo", "--out", str(tmp_path / "r")])
  assert code == 2
  assert capsys.readouterr().err.strip().splitlines()[-1].startswith("error: unknown agent 'ppo'")
  assert not (tmp_path / "r").exists()


def test_validate_refuses_a_scene_the_environment_does_not_have():
  spec = registry.get("grasp")
  cfg = config.EnvConfig()
  spec.validate(cfg)  # its own scenes pass
  other = dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, scene="stow"))
  with pytest.raises(ValueError, match=r"no scene 'stow'; set sim.scene to one of: static, dock"):
    spec.validate(other)
