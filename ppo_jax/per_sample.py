"""Per-sample gradients of the PPO loss and the heavy-tail diagnostics built on them.

The paper behind both: Garg et al., "On Proximal Policy Optimization's Heavy-tailed
Gradients" (ICML 2021); docs/papers.md.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

from ppo_jax import heavy_tails, losses
from ppo_jax.types import Batch


def grads(loss_fn, params, batch: Batch, hp, beta, axis_name: str | None = None):
    """∇θ of each sample's loss; params-shaped leaves with a leading [N].

    The minibatch's advantage normalization is applied first, so that each sample's loss is
    its term of the minibatch loss and the mean of these is the minibatch gradient. With
    `axis_name`, `batch` is this device's equal share of the minibatch (normalized over all).
    """
    batch = batch.replace(advantage=losses.normalize(batch.advantage, hp.norm_adv, axis_name))
    hp = hp.replace(norm_adv=jnp.zeros_like(hp.norm_adv))
    one = lambda sample: jax.tree.map(lambda x: x[None], sample)  # noqa: E731
    return jax.vmap(lambda s: jax.grad(lambda p: loss_fn(p, one(s), hp, beta)[0])(params))(batch)


def flatten(per_sample) -> jax.Array:
    """A pytree of [N, ...] leaves as one float32 [N, D] array."""
    leaves = jax.tree.leaves(per_sample)
    return jnp.concatenate([x.reshape(x.shape[0], -1) for x in leaves], axis=1)


def gradient_tails(per_sample, key) -> dict:
    """Heavy-tail statistics of per-sample gradients ([N, ...] leaves): the kurtosis and
    α-index of their norms and the fraction of 100 random projections that pass the
    Anderson–Darling normality test."""
    g = flatten(per_sample)
    norms = jnp.linalg.norm(g, axis=1)
    return {"kurtosis": heavy_tails.kurtosis(norms), "alpha": heavy_tails.alpha_index(norms),
            "gaussian": heavy_tails.gaussian_fraction(g, key)}
