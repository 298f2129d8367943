"""The inner PPO update: epochs × shuffled minibatches, each a `lax.scan`, with optax Adam.

The program always runs Config.num_epochs epochs; the traced budget K = hp.epochs and the
KL early stopping mask what is applied, so K and d_target can be vmapped.
KL early stopping (Dossa et al. 2021, Algorithm 1): after each epoch the mean KL(π_old‖π) is
measured on the epoch's last minibatch with Config.kl_estimator; above hp.kl_target,
KLE-Stop (kl_mode 1) makes no further policy updates on this batch and KLE-Rollback
(kl_mode 2) also restores the policy (its parameters and Adam state) to what it was before
that epoch. In both, the value network keeps training for the rest of the K epochs, as in
spinningup, whose early stopping acts on the policy only. With a shared torso, the torso
counts as policy.
With an `axis_name` (one run over several devices, `ppo_jax.multi_device`), every device
holds the whole batch and takes the same shuffles, trains on its equal share of each
minibatch, and the gradients, loss metrics and early-stopping KL are averaged over devices.
"""
from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import optax

from ppo_jax import advantages, heavy_tails, losses, networks, per_sample, robust
from ppo_jax.networks import POLICY_PARTS, VALUE_PARTS
from ppo_jax.types import Batch, Unrolls

GROUPS = {"policy": POLICY_PARTS, "value": VALUE_PARTS}


class Learner(NamedTuple):
    """What a minibatch step updates: params and the {"policy", "value"} Adam states."""

    params: Any
    opt_state: Any


class EpochCarry(NamedTuple):
    """The epoch scan's carry; stopped (0/1), applied (policy epochs kept) and kl_last are float32 []."""

    params: Any
    opt_state: Any
    stopped: jax.Array
    applied: jax.Array
    kl_last: jax.Array


def split_groups(tree) -> dict:
    """{"policy": {...}, "value": {...}} from a params-shaped dict."""
    return {g: {k: tree[k] for k in parts if k in tree} for g, parts in GROUPS.items()}


def join_groups(groups) -> dict:
    return groups["policy"] | groups["value"]


def optimizers(hp, progress) -> dict:
    """Adam (ε = hp.adam_eps) per group; step lr·(1 − anneal·progress), progress in [0, 1]."""
    decay = 1.0 - hp.anneal_lr * progress
    return {"policy": optax.chain(optax.scale_by_adam(eps=hp.adam_eps), optax.scale_by_learning_rate(hp.lr * decay)),
            "value": optax.chain(optax.scale_by_adam(eps=hp.adam_eps),
                                 optax.scale_by_learning_rate(hp.lr_critic * decay))}


def init_opt_state(params, hp) -> dict:
    txs = optimizers(hp, 0.0)
    return {g: txs[g].init(p) for g, p in split_groups(params).items()}


def make_loss_fn(nets, kl_estimator: str, axis_name: str | None = None, unrolls: bool = False):
    """loss(params, batch, hp, beta) -> (loss, metrics); with `axis_name`, of a device's share
    of a minibatch (`losses.ppo_loss`).

    unrolls: `batch` is `Unrolls` [N, U, ...], and the loss first recomputes each unroll's GAE
    with the critic being trained (`unroll_gae`), as Brax PPO's does.
    """
    def loss_fn(params, batch: Batch, hp, beta):
        if unrolls:
            value, batch = unroll_gae(nets.value(params, batch.obs, hp), nets.value(params, batch.boot_obs, hp),
                                      batch, hp)
        else:
            value = nets.value(params, batch.obs, hp)
        dist = nets.policy(params, batch.obs, hp)
        return losses.ppo_loss(dist, value, batch, hp, beta, nets.discrete, kl_estimator, axis_name, nets.squash)
    return loss_fn


def unroll_gae(values, boot_values, u: Unrolls, hp) -> tuple[jax.Array, Batch]:
    """GAE over each unroll from the current critic's values [N, U] and its V(boot_obs) [N];
    returns (values [N·U], the flat Batch with those advantages and targets, gradient-free).

    The next value of step t is V(obs_{t+1}) inside the unroll and V(boot_obs) after its last
    step; at a truncation before the last step it is the rollout critic's V(final obs).
    """
    inside = jnp.concatenate([values[:, 1:], boot_values[:, None]], axis=1)
    stored = jnp.concatenate([u.final_value[:, :-1], boot_values[:, None]], axis=1)
    next_values = jnp.where(u.truncation > 0, stored, inside)
    adv, target = advantages.gae(u.reward.T, values.T, next_values.T, u.termination.T, u.truncation.T,
                                 hp.gamma, hp.gae_lambda, hp.trunc_bootstrap, hp.next_target)
    flat = lambda x: x.reshape((-1,) + x.shape[2:])
    batch = Batch(obs=flat(u.obs), action=flat(u.action), log_prob=flat(u.log_prob),
                  dist=jax.tree.map(flat, u.dist), value=flat(u.value),
                  advantage=jax.lax.stop_gradient(adv.T.reshape(-1)), target=jax.lax.stop_gradient(target.T.reshape(-1)))
    return values.reshape(-1), batch


def make_log_ratio_fn(nets):
    """log_ratio(params, batch, hp) -> log π(a|s) − log π_old(a|s), float [N]."""
    def log_ratio_fn(params, batch: Batch, hp):
        return networks.log_prob(nets.policy(params, batch.obs, hp), batch.action, nets.discrete) - batch.log_prob
    return log_ratio_fn


def _where(cond, a, b):
    return jax.tree.map(lambda x, y: jnp.where(cond, x, y), a, b)


def tail_probe(loss_fn, log_ratio_fn, params, probe: Batch, hp, beta, key) -> dict:
    """Heavy-tail statistics at `params` of the probe's per-sample gradients, actor and critic
    apart, and the kurtosis of its likelihood ratios; {name: float32 []}."""
    per = split_groups(per_sample.grads(loss_fn, params, probe, hp, beta))
    k_actor, k_critic = jax.random.split(key)
    out = {}
    for name, group, k in (("actor", "policy", k_actor), ("critic", "value", k_critic)):
        out |= {f"{name}_{stat}": v for stat, v in per_sample.gradient_tails(per[group], k).items()}
    return out | {"ratio_kurtosis": heavy_tails.kurtosis(jnp.exp(log_ratio_fn(params, probe, hp)))}


def inner_update(loss_fn, txs, params, opt_state, batch: Batch, key, hp, beta,
                 num_epochs: int, num_minibatches: int, *, gmom_blocks: int = 0,
                 gmom_iterations: int = 100, tail_samples: int = 0, log_ratio_fn=None,
                 axis_name: str | None = None, tail_due=True):
    """Run the epochs; returns (θ*, opt_state, metrics).

    batch: N = num_minibatches × minibatch-size samples (transitions, or the unrolls of an
    `Unrolls` batch, which a loss made with unrolls=True takes), reshuffled each epoch. metrics are
    averaged over the minibatch steps within the budget K, plus `epochs_applied` (policy
    epochs kept), `kl_last` (the last early-stopping KL measured) and `grad_norm`.
    gmom_blocks > 0: per-sample gradients at every step; where hp.gmom is 1 their GMOM over
    that many blocks replaces the minibatch gradient (ROBUST-PPO-NOCLIP's aggregation).
    tail_samples > 0 and tail_due (a bool, traced; where it is not batched, a branch that skips the
    probe, else a select): `tail_probe` at the start of each epoch (the policy frozen) on the first
    tail_samples samples of its first minibatch; metrics["tails"] holds each statistic [num_epochs]
    (epoch 0 on-policy, the rest off-policy; NaN beyond the budget K).
    axis_name: `batch` is the whole batch on every device of that mesh axis, `loss_fn` one
    made with the same axis_name; each device steps on its share of every minibatch, the
    minibatch size a multiple of the device count. The results are the same on every device.
    """
    grad_fn = jax.value_and_grad(loss_fn, has_aux=True)
    n = batch.obs.shape[0]
    clip = optax.clip_by_global_norm(jnp.where(hp.clip_grad > 0, hp.max_grad_norm, jnp.inf))
    budget = hp.epochs
    mean = (lambda x: x) if axis_name is None else (lambda x: jax.lax.pmean(x, axis_name))

    def minibatch_step(carry: Learner, mb, on):
        params, opt_state = carry.params, carry.opt_state
        (_, metrics), grads = grad_fn(params, mb, hp, beta)
        grads, metrics = mean(grads), mean(metrics)
        if gmom_blocks:
            per = per_sample.grads(loss_fn, params, mb, hp, beta, axis_name)
            if axis_name is not None:
                per = jax.lax.all_gather(per, axis_name, axis=0, tiled=True)
            per = split_groups(per)
            robust_grads = join_groups({g: robust.gmom_tree(v, gmom_blocks, gmom_iterations) for g, v in per.items()})
            grads = _where(hp.gmom > 0, robust_grads, grads)
        grads = split_groups(grads)
        grads = {g: jax.tree.map(lambda x: x * on[g], grads[g]) for g in grads}
        grad_norm = optax.tree.norm(grads)
        grads, _ = clip.update(grads, clip.init(grads))
        groups = split_groups(params)
        new_params, new_opt = {}, {}
        for g, tx in txs.items():
            updates, state = tx.update(grads[g], opt_state[g], groups[g])
            new_params[g] = _where(on[g] > 0, optax.apply_updates(groups[g], updates), groups[g])
            new_opt[g] = _where(on[g] > 0, state, opt_state[g])
        return Learner(join_groups(new_params), new_opt), metrics | {"grad_norm": grad_norm}

    def epoch(carry: EpochCarry, xs):
        params, opt_state = carry.params, carry.opt_state
        index, epoch_key = xs
        in_budget = (index < budget).astype(jnp.float32)
        on = {"policy": in_budget * (1.0 - carry.stopped), "value": in_budget}
        perm = jax.random.permutation(epoch_key, n)
        if axis_name is None:
            minibatches = jax.tree.map(
                lambda x: x[perm].reshape((num_minibatches, n // num_minibatches) + x.shape[1:]), batch)
        else:
            devices = jax.lax.axis_size(axis_name)
            share = perm.reshape(num_minibatches, devices, n // (num_minibatches * devices))
            share = jnp.take(share, jax.lax.axis_index(axis_name), axis=1)
            minibatches = jax.tree.map(lambda x: x[share], batch)
        tails = {}
        if tail_samples:
            probe = jax.tree.map(lambda x: x[perm[:tail_samples]], batch)
            probe_fn = lambda: tail_probe(loss_fn, log_ratio_fn, params, probe, hp, beta, jax.random.fold_in(epoch_key, 1))
            shapes = jax.eval_shape(probe_fn)
            tails = jax.lax.cond(tail_due, probe_fn,
                                 lambda: jax.tree.map(lambda s: jnp.full(s.shape, jnp.nan, s.dtype), shapes))
            tails = {k: jnp.where(in_budget > 0, v, jnp.nan) for k, v in tails.items()}
        trained, metrics = jax.lax.scan(
            lambda c, mb: minibatch_step(c, mb, on), Learner(params, opt_state), minibatches)
        new_params, new_opt = trained.params, trained.opt_state

        last = jax.tree.map(lambda x: x[-1], minibatches)
        kl = mean(loss_fn(new_params, last, hp, beta)[1]["kl"])
        crossed = (on["policy"] > 0) & (hp.kl_mode > 0) & (kl > hp.kl_target)
        rollback = crossed & (hp.kl_mode == 2)
        groups, old = split_groups(new_params), split_groups(params)
        groups["policy"] = _where(rollback, old["policy"], groups["policy"])
        new_opt = new_opt | {"policy": _where(rollback, opt_state["policy"], new_opt["policy"])}
        carry = EpochCarry(
            params=join_groups(groups), opt_state=new_opt,
            stopped=jnp.maximum(carry.stopped, crossed.astype(jnp.float32)),
            applied=carry.applied + on["policy"] * (1.0 - rollback.astype(jnp.float32)),
            kl_last=jnp.where(on["policy"] > 0, kl, carry.kl_last))
        return carry, (metrics, in_budget, tails)

    zero = jnp.zeros((), jnp.float32)
    final, (metrics, weight, tails) = jax.lax.scan(
        epoch, EpochCarry(params, opt_state, stopped=zero, applied=zero, kl_last=zero),
        (jnp.arange(num_epochs), jax.random.split(key, num_epochs)))
    weight = weight[:, None] / (weight.sum() * num_minibatches)
    metrics = jax.tree.map(lambda m: jnp.sum(m * weight), metrics)
    metrics = metrics | {"epochs_applied": final.applied, "kl_last": final.kl_last}
    return final.params, final.opt_state, metrics | ({"tails": tails} if tail_samples else {})
