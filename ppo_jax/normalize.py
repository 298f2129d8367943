"""Running mean and variance (Chan et al.'s parallel update), for observation normalization
and reward scaling as in openai/baselines' VecNormalize."""
from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct


@struct.dataclass
class RunningStats:
    """Mean and (population) variance of every sample seen; shape [] or [obs_size]."""

    count: jax.Array
    mean: jax.Array
    var: jax.Array

    @classmethod
    def zeros(cls, shape=()) -> "RunningStats":
        # count starts at a tiny positive number, as baselines' RunningMeanStd (epsilon=1e-4)
        return cls(jnp.full((), 1e-4, jnp.float32), jnp.zeros(shape, jnp.float32), jnp.ones(shape, jnp.float32))


def update(stats: RunningStats, batch, axis_name: str | None = None) -> RunningStats:
    """Merge a batch [N, *shape] into the stats.

    With `axis_name`, `batch` is this device's equal share of the samples along that mesh
    axis, and all devices' samples are merged.
    """
    if axis_name is None:
        n = batch.shape[0]
        b_mean, b_var = batch.mean(axis=0), batch.var(axis=0)
    else:
        n = batch.shape[0] * jax.lax.axis_size(axis_name)
        b_mean = jax.lax.pmean(batch.mean(axis=0), axis_name)
        b_var = jax.lax.pmean(jnp.mean((batch - b_mean) ** 2, axis=0), axis_name)
    total = stats.count + n
    delta = b_mean - stats.mean
    mean = stats.mean + delta * n / total
    m2 = stats.var * stats.count + b_var * n + delta**2 * stats.count * n / total
    return RunningStats(total, mean, m2 / total)


def normalize(stats: RunningStats, x, on, clip: float = 10.0):
    """clip((x − mean)/√(var + 1e-8), ±clip) where on=1, else x."""
    z = jnp.clip((x - stats.mean) / jnp.sqrt(stats.var + 1e-8), -clip, clip)
    return jnp.where(on > 0, z, x)


def scale_rewards(stats: RunningStats, rewards, on, constant=1.0, clip: float = 10.0):
    """clip(r/√(var + 1e-8), ±clip) where on=1 (var that of the running discounted return),
    else r; then times `constant` (Brax's reward_scaling)."""
    return jnp.where(on > 0, jnp.clip(rewards / jnp.sqrt(stats.var + 1e-8), -clip, clip), rewards) * constant
