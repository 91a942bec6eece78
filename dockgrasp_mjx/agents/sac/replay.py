"""Replay buffer as a pytree in device memory, its insert position and size inside it.

Storage per transition (float32): obs + next_obs (2 * obs_size), action (action_size), reward,
discount and mask (3) -> `bytes_per_transition(obs, act) = 4 * (2 * obs + act + 3)` bytes
(30-dim obs, 5-dim action: 272 bytes; 1M transitions: 272 MB).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct


@struct.dataclass
class Transition:
  """A batch of transitions (leading axes arbitrary).

  Attributes:
    obs: observation, (..., obs_size).
    action: action in [-1, 1], (..., action_size).
    reward: reward, (...).
    discount: 1 - terminal (0 where the episode ended in a terminal state; time-outs keep 1);
      of an n-step transition (`n_step`), gamma^(n-1) times that of its n steps.
    next_obs: observation after the step (pre-reset), (..., obs_size).
    mask: 1 for a real transition, 0 for padding (e.g. steps after a terminal).
  """

  obs: jax.Array
  action: jax.Array
  reward: jax.Array
  discount: jax.Array
  next_obs: jax.Array
  mask: jax.Array


def n_step(window: Transition, gamma: jax.Array) -> Transition:
  """The k-step transition from the first of k consecutive ones (leading axis k, oldest first):
  reward sum_i gamma^i r_i over the steps before a terminal, discount gamma^(k-1) times 1 - any
  terminal, next_obs after the last step; obs, action and mask of the first. The critic target
  r + gamma * discount * Q(next_obs) is then the k-step return."""
  k = window.reward.shape[0]
  ret = jnp.zeros_like(window.reward[0])
  alive = jnp.ones_like(ret)
  for i in range(k):
    ret = ret + gamma**i * alive * window.reward[i]
    alive = alive * window.discount[i]
  return Transition(
    obs=window.obs[0],
    action=window.action[0],
    reward=ret,
    discount=alive * gamma ** (k - 1),
    next_obs=window.next_obs[-1],
    mask=window.mask[0],
  )


@struct.dataclass
class Replay:
  """Ring buffer.

  Attributes:
    data: Transition with leading axis `capacity`.
    position: next write index.
    size: number of valid entries (<= capacity).
  """

  data: Transition
  position: jax.Array
  size: jax.Array

  @property
  def capacity(self) -> int:
    return self.data.reward.shape[0]


def bytes_per_transition(obs_size: int, action_size: int) -> int:
  return 4 * (2 * obs_size + action_size + 3)


def check_fits(
  capacity: int, obs_size: int, action_size: int, free_bytes: int | None, fraction: float = 0.5
) -> int:
  """Bytes the buffer needs; raises if above `fraction` of `free_bytes` (None: unknown, no check)."""
  need = capacity * bytes_per_transition(obs_size, action_size)
  if free_bytes is not None and need > fraction * free_bytes:
    raise ValueError(
      f"replay buffer of {capacity:,} transitions needs {need / 2**30:.2f} GiB, more than "
      f"{fraction:.0%} of the device's {free_bytes / 2**30:.2f} GiB; lower --replay-size"
    )
  return need


def init(capacity: int, obs_size: int, action_size: int) -> Replay:
  if capacity <= 0:
    raise ValueError(f"replay capacity must be >= 1, got {capacity}")
  z = lambda *s: jnp.zeros((capacity,) + s, jnp.float32)
  data = Transition(
    obs=z(obs_size), action=z(action_size), reward=z(), discount=z(), next_obs=z(obs_size), mask=z()
  )
  return Replay(data=data, position=jnp.zeros((), jnp.int32), size=jnp.zeros((), jnp.int32))


def insert(buf: Replay, batch: Transition) -> Replay:
  """Appends a batch (leading axis n <= capacity), wrapping around the end."""
  n = batch.reward.shape[0]
  cap = buf.capacity
  if n > cap:
    raise ValueError(f"cannot insert {n} transitions into a buffer of capacity {cap}")
  idx = (buf.position + jnp.arange(n)) % cap
  data = jax.tree.map(lambda d, b: d.at[idx].set(b.astype(d.dtype)), buf.data, batch)
  return Replay(data=data, position=(buf.position + n) % cap, size=jnp.minimum(buf.size + n, cap))


def sample(buf: Replay, key: jax.Array, batch_size: int) -> Transition:
  """Uniform sample (with replacement) from the valid entries."""
  idx = jax.random.randint(key, (batch_size,), 0, jnp.maximum(buf.size, 1))
  return jax.tree.map(lambda d: d[idx], buf.data)
