"""PPO's losses as pure functions returning (loss, metrics)."""
from __future__ import annotations

import jax
import jax.numpy as jnp

from ppo_jax import networks


def clipped_surrogate(ratio, advantage, clip_eps):
    """−E[min(r·A, clip(r, 1−ε, 1+ε)·A)]; ratio, advantage [N] -> scalar."""
    unclipped = ratio * advantage
    clipped = jnp.clip(ratio, 1.0 - clip_eps, 1.0 + clip_eps) * advantage
    return -jnp.mean(jnp.minimum(unclipped, clipped))


def surrogate(ratio, advantage, clip_eps, clip):
    """The clipped surrogate where clip=1, else the plain importance-weighted −E[r·A]."""
    return jnp.where(clip > 0, clipped_surrogate(ratio, advantage, clip_eps), -jnp.mean(ratio * advantage))


def value_loss(value, old_value, target, clip_eps, clip):
    """½E[(V − target)²], or with clip=1 ½E[max((V − t)², (V_old + clip(V − V_old, ±ε) − t)²)]."""
    plain = (value - target) ** 2
    clipped_value = old_value + jnp.clip(value - old_value, -clip_eps, clip_eps)
    clipped = jnp.maximum(plain, (clipped_value - target) ** 2)
    return 0.5 * jnp.mean(jnp.where(clip > 0, clipped, plain))


def normalize(x, on, axis_name: str | None = None):
    """(x − mean)/(std + 1e-8) where on=1, else x; x [N].

    With `axis_name`, x is this device's equal share of the samples and the mean and std are
    those of all devices' samples together.
    """
    if axis_name is None:
        return jnp.where(on > 0, (x - x.mean()) / (x.std() + 1e-8), x)
    mean = jax.lax.pmean(x.mean(), axis_name)
    std = jnp.sqrt(jax.lax.pmean(jnp.mean((x - mean) ** 2), axis_name))
    return jnp.where(on > 0, (x - mean) / (std + 1e-8), x)


def kl_estimates(log_ratio):
    """Approximate KL(π_old‖π) from log(π/π_old) of samples of π_old: k1 and k3 (Schulman)."""
    return {"approx_kl_k1": jnp.mean(-log_ratio),
            "approx_kl_k3": jnp.mean(jnp.expm1(log_ratio) - log_ratio)}


def mean_kl(estimator: str, old_dist, new_dist, log_ratio, discrete: bool):
    """Mean KL(π_old‖π) over a batch by the chosen estimator: analytic, k1 or k3."""
    if estimator == "analytic":
        return jnp.mean(networks.kl(old_dist, new_dist, discrete))
    return kl_estimates(log_ratio)["approx_kl_" + estimator]


def ppo_loss(new_dist, value, batch, hp, beta, discrete: bool, kl_estimator: str,
             axis_name: str | None = None, squash: bool = False):
    """Total loss and its parts for one minibatch.

    L = surrogate + vf_coef·value_loss − ent_coef·entropy + β·KL(π_old‖π); `batch` a Batch
    of N samples, `beta` the current KL-penalty coefficient (0: no penalty). With
    `axis_name`, `batch` is this device's equal share of the minibatch: the advantages are
    normalized over the whole minibatch, and the loss and metrics are this share's means
    (their `pmean` is the minibatch's). With `squash` (a tanh-squashed Gaussian policy) the
    entropy is the one-sample estimate at the rollout's own standard-normal noise, recovered from
    the stored sample and the behaviour policy.
    """
    log_ratio = networks.log_prob(new_dist, batch.action, discrete) - batch.log_prob
    ratio = jnp.exp(log_ratio)
    advantage = jnp.clip(normalize(batch.advantage, hp.norm_adv, axis_name), -hp.adv_clip, hp.adv_clip)
    pg = surrogate(ratio, advantage, hp.clip_eps, hp.clip_surrogate)
    vl = value_loss(value, batch.value, batch.target, hp.clip_eps, hp.clip_value)
    if squash:
        old_mean, old_log_std = batch.dist
        noise = jax.lax.stop_gradient((batch.action - old_mean) / jnp.exp(old_log_std))
        ent = jnp.mean(networks.squashed_entropy(new_dist, noise))
    else:
        ent = jnp.mean(networks.entropy(new_dist, discrete))
    kl = mean_kl(kl_estimator, batch.dist, new_dist, log_ratio, discrete)
    total = pg + hp.vf_coef * vl - hp.ent_coef * ent + beta * kl
    metrics = {"policy_loss": pg, "value_loss": vl, "entropy": ent, "kl": kl,
               "clip_frac": jnp.mean((jnp.abs(ratio - 1.0) > hp.clip_eps).astype(jnp.float32)),
               **kl_estimates(log_ratio)}
    return total, metrics
