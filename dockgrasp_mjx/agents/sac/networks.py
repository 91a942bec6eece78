"""Flax networks of SAC: a tanh-Gaussian actor and twin critics, plus running obs normalisation."""

from __future__ import annotations

from collections.abc import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
from flax import struct

LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0


class MLP(nn.Module):
  """ReLU multilayer perceptron with a linear output layer; layer_norm: LayerNorm after each
  hidden Dense, before the ReLU."""

  hidden: Sequence[int]
  out: int
  layer_norm: bool = False

  @nn.compact
  def __call__(self, x):
    for h in self.hidden:
      x = nn.Dense(h)(x)
      if self.layer_norm:
        x = nn.LayerNorm()(x)
      x = nn.relu(x)
    return nn.Dense(self.out)(x)


class Actor(nn.Module):
  """Gaussian policy head: returns (mean, log_std) of the pre-tanh action."""

  hidden: Sequence[int]
  action_size: int

  @nn.compact
  def __call__(self, obs):
    out = MLP(self.hidden, 2 * self.action_size)(obs)
    mean, log_std = jnp.split(out, 2, axis=-1)
    return mean, jnp.clip(log_std, LOG_STD_MIN, LOG_STD_MAX)


class TwinCritic(nn.Module):
  """Two independent Q(s, a) networks; returns (..., 2), or with atoms >= 2 the logits of two
  categorical return distributions, (..., 2, atoms)."""

  hidden: Sequence[int]
  layer_norm: bool = False
  atoms: int = 0

  @nn.compact
  def __call__(self, obs, action):
    x = jnp.concatenate([obs, action], axis=-1)
    out = max(self.atoms, 1)
    q1 = MLP(self.hidden, out, self.layer_norm, name="q1")(x)
    q2 = MLP(self.hidden, out, self.layer_norm, name="q2")(x)
    if self.atoms:
      return jnp.stack([q1, q2], axis=-2)
    return jnp.concatenate([q1, q2], axis=-1)


def project_categorical(atoms_z: jax.Array, probs: jax.Array, support: jax.Array) -> jax.Array:
  """C51 projection: the distribution with mass `probs` (..., K) at the points `atoms_z` (..., K)
  spread onto the evenly spaced `support` (K,) by linear interpolation between its two nearest
  atoms (points outside the support go to its ends). Returns (..., K) probabilities."""
  dz = support[1] - support[0]
  b = (jnp.clip(atoms_z, support[0], support[-1]) - support[0]) / dz  # (..., K) in [0, K-1]
  i = jnp.arange(support.shape[0], dtype=b.dtype)
  hat = jnp.maximum(0.0, 1.0 - jnp.abs(b[..., :, None] - i))  # (..., K source, K target)
  return jnp.sum(probs[..., :, None] * hat, axis=-2)


def sample_tanh_gaussian(mean: jax.Array, log_std: jax.Array, key: jax.Array):
  """Reparameterised tanh-Gaussian sample and its log-probability (summed over action dims)."""
  return tanh_gaussian(mean, log_std, jax.random.normal(key, mean.shape))


def tanh_gaussian(mean: jax.Array, log_std: jax.Array, eps: jax.Array):
  """tanh(mean + std * eps) and its log-probability (summed over action dims) for standard
  normal draws eps."""
  std = jnp.exp(log_std)
  u = mean + std * eps
  a = jnp.tanh(u)
  logp = -0.5 * (eps**2 + 2 * log_std + jnp.log(2 * jnp.pi))
  # log|d tanh(u)/du| = log(1 - tanh(u)^2), in a numerically stable form.
  logp = logp - 2.0 * (jnp.log(2.0) - u - jax.nn.softplus(-2.0 * u))
  return a, jnp.sum(logp, axis=-1)


@struct.dataclass
class Normalizer:
  """Running mean / variance of observations (parallel Welford merge).

  Attributes:
    count: number of samples seen.
    mean: (obs_size,) running mean.
    m2: (obs_size,) running sum of squared deviations.
  """

  count: jax.Array
  mean: jax.Array
  m2: jax.Array

  @classmethod
  def create(cls, size: int) -> Normalizer:
    return cls(count=jnp.zeros(()), mean=jnp.zeros(size), m2=jnp.zeros(size))

  def update(self, x: jax.Array) -> Normalizer:
    """Merges a batch x (..., obs_size)."""
    x = x.reshape(-1, x.shape[-1])
    n = jnp.float32(x.shape[0])
    bmean = x.mean(0)
    bm2 = ((x - bmean) ** 2).sum(0)
    tot = self.count + n
    delta = bmean - self.mean
    mean = self.mean + delta * n / tot
    m2 = self.m2 + bm2 + delta**2 * self.count * n / tot
    return Normalizer(count=tot, mean=mean, m2=m2)

  def __call__(self, x: jax.Array, enabled: bool = True) -> jax.Array:
    if not enabled:
      return x
    var = jnp.where(self.count > 1, self.m2 / jnp.maximum(self.count - 1, 1), 1.0)
    return jnp.clip((x - self.mean) / jnp.sqrt(var + 1e-6), -10.0, 10.0)
