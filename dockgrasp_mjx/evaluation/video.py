"""Offscreen rendering of recorded episodes, with the water surface drawn at the wave elevation.

Headless: set MUJOCO_GL=egl (or osmesa) before mujoco is imported (the CLIs do). Episodes are
simulated in MJX; their qpos per control step are replayed here in C MuJoCo (kinematics only).
The flat water plane of the scene is hidden and replaced by a grid of tiles whose heights follow
waves.elevation at each frame's time.
"""

from __future__ import annotations

import copy
import pathlib

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from dockgrasp_mjx.physics import waves

WATER_RGBA = np.array([0.1, 0.35, 0.6, 0.9], dtype=np.float32)


class EpisodeRenderer:
  """Renders frames of one scene from qpos + wave parameters.

  Args:
    m: the scene's C model (copied; its flat water plane is made invisible).
    width, height: frame size, px.
    water_extent_m: half-size of the drawn water grid around the hull, m.
    water_tiles: tiles per side of the water grid.
  """

  def __init__(
    self,
    m: mujoco.MjModel,
    width: int = 640,
    height: int = 480,
    water_extent_m: float = 8.0,
    water_tiles: int = 48,
  ):
    self.m = copy.copy(m)
    self.has_water = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_GEOM, "water") >= 0
    if self.has_water:
      self.m.geom_rgba[self.m.geom("water").id, 3] = 0.0
    self.d = mujoco.MjData(self.m)
    self.renderer = mujoco.Renderer(self.m, height, width, max_geom=10000)
    self.cam = mujoco.MjvCamera()
    self.cam.lookat[:] = [0.0, 2.3, 0.5]
    self.cam.distance = 5.5
    self.cam.azimuth = -125.0
    self.cam.elevation = -22.0
    n = water_tiles
    c = (np.arange(n) + 0.5) / n * 2 * water_extent_m - water_extent_m
    gx, gy = np.meshgrid(c, c + 1.5)
    self._xy = np.stack([gx.ravel(), gy.ravel()], -1)
    self._tile = 2 * water_extent_m / n
    self._eta = jax.jit(waves.elevation)

  def frame(self, qpos: np.ndarray, t: float, wave: waves.WaveParams | None) -> np.ndarray:
    """(H, W, 3) uint8 image of the state qpos at time t (s)."""
    self.d.qpos[:] = qpos
    self.d.time = t
    mujoco.mj_forward(self.m, self.d)
    self.renderer.update_scene(self.d, self.cam)
    if self.has_water:
      eta = (
        np.zeros(len(self._xy))
        if wave is None
        else np.asarray(self._eta(wave, jnp.asarray(self._xy), jnp.float32(t)))
      )
      self._add_water(eta)
    return self.renderer.render()

  def _add_water(self, eta: np.ndarray) -> None:
    scn = self.renderer.scene
    half = np.array([self._tile / 2, self._tile / 2, 0.01])
    mat = np.eye(3).ravel()
    for (x, y), z in zip(self._xy, eta):
      if scn.ngeom >= scn.maxgeom:
        break
      g = scn.geoms[scn.ngeom]
      mujoco.mjv_initGeom(
        g, mujoco.mjtGeom.mjGEOM_BOX, half, np.array([x, y, z - 0.01]), mat, WATER_RGBA
      )
      scn.ngeom += 1

  def close(self) -> None:
    self.renderer.close()


def _encode(dest: str, frames: list[np.ndarray], fps: float, suffix: str) -> None:
  import imageio.v2 as imageio

  if suffix == ".gif":
    imageio.mimsave(dest, frames, duration=1.0 / fps, loop=0)
  else:
    imageio.mimsave(dest, frames, fps=fps, codec="libx264", quality=7, macro_block_size=8)


def _encoded(frames, fps: float, suffix: str, folder, prefix: str) -> pathlib.Path:
  """frames encoded into a new temporary file in `folder` (None: the system's temporary folder)
  whose name ends in `suffix`; removed again if the encoding fails or is interrupted."""
  import os
  import tempfile

  fd, tmp = tempfile.mkstemp(dir=folder, prefix=prefix, suffix=suffix)
  os.close(fd)
  try:
    _encode(tmp, frames, fps, suffix)
  except BaseException:
    pathlib.Path(tmp).unlink(missing_ok=True)
    raise
  return pathlib.Path(tmp)


def write_video(
  path: pathlib.Path, frames: list[np.ndarray], fps: float, log=None
) -> pathlib.Path | None:
  """Writes frames as .mp4 (imageio-ffmpeg) or .gif, whole or not at all: encoded into a
  temporary file beside `path`, then renamed (a failed or interrupted write leaves neither a
  half-written video nor the temporary file).

  Where `path` cannot be written (its folder full or gone), `log` None raises the OSError; else
  the video is encoded into the system's temporary folder instead and `log` (e.g. print) gets one
  line saying where (files.write_or_copy's message). Returns where the video went (None: nowhere).
  """
  import os

  path = pathlib.Path(path)
  suffix = path.suffix.lower()
  if suffix not in (".gif", ".mp4"):
    raise ValueError(f"video path must end in .mp4 or .gif, got {path.name!r}")
  try:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _encoded(frames, fps, suffix, path.parent, f".{path.name}.tmp.")
    try:
      os.replace(tmp, path)
    except BaseException:
      tmp.unlink(missing_ok=True)
      raise
    return path
  except OSError as e:
    if log is None:
      raise
    why = e.strerror or type(e).__name__
    try:
      copy = _encoded(frames, fps, suffix, None, f"dockgrasp_{path.stem}_")
    except OSError:
      import tempfile

      log(f"error: could not write {path} ({why}), nor a copy in {tempfile.gettempdir()}")
      return None
    log(f"error: could not write {path} ({why}); a copy is at {copy}")
    return copy


def _label(img: np.ndarray, text: str) -> np.ndarray:
  from PIL import Image, ImageDraw

  im = Image.fromarray(img)
  draw = ImageDraw.Draw(im)
  draw.rectangle([0, 0, 8 + 7 * len(text), 22], fill=(0, 0, 0))
  draw.text((5, 5), text, fill=(255, 255, 255))
  return np.asarray(im)


def record_episode(env, policy, key: jax.Array, n_steps: int, params=None):
  """One episode of `policy(params, env, state)`: (qpos (T+1, nq), time (T+1,), wave, success)."""

  def run(k):
    state = env.reset(k)

    def body(state, _):
      state = env.step(state, policy(params, env, state))
      d = state.pipeline_state.data
      return state, (d.qpos, d.time, state.metrics["success"])

    last, (qpos, t, succ) = jax.lax.scan(body, state, None, length=n_steps)
    d0 = state.pipeline_state.data
    return (
      jnp.concatenate([d0.qpos[None], qpos]),
      jnp.concatenate([d0.time[None], t]),
      state.pipeline_state.wave,
      succ[-1],
    )

  qpos, t, wave, succ = jax.jit(run)(key)
  return np.asarray(qpos), np.asarray(t), wave, bool(succ > 0.5)


def policy_video(
  cfgs: list[tuple[str, object]],
  policy,
  path: pathlib.Path,
  seed: int = 0,
  width: int = 640,
  height: int = 480,
  params=None,
  log=None,
) -> pathlib.Path | None:
  """Renders one episode per (label, EnvConfig) with `policy` into one video file (write_video;
  `log`: its log, None raises where the file cannot be written)."""
  from dockgrasp_mjx.envs import registry

  frames = []
  key = jax.random.PRNGKey(seed)
  fps = None
  for label, cfg in cfgs:
    env = registry.make(cfg)
    key, sub = jax.random.split(key)
    qpos, t, wave, succ = record_episode(env, policy, sub, cfg.horizon, params)
    r = EpisodeRenderer(env.sim.m, width, height)
    text = f"{label}  {'success' if succ else 'failure'}"
    for q, ti in zip(qpos, t):
      frames.append(
        _label(r.frame(q, float(ti), wave if env.scene.floating else None), f"{text}  t={ti:4.1f}s")
      )
    r.close()
    fps = 1.0 / cfg.ctrl_dt
  return write_video(path, frames, fps, log)
