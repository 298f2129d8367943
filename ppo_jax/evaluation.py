"""Deterministic evaluation: a batch of full episodes on fresh envs, pure and vmappable.

Shared by the training program (`Config.eval_every`) and `experiments.evaluate` (a saved run
folder). Each episode runs on the unwrapped task (no auto-reset) until it terminates or
reaches the step cap; an episode that has ended adds nothing more.
"""
from __future__ import annotations

from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp

from ppo_jax import networks

EVAL_STREAM = 0x65766C  # fold_in data: the evaluation's key, apart from the training's splits


class Episodes(NamedTuple):
    """Totals of a batch of played episodes, each float32 [episodes] (or [runs, episodes])."""

    returns: jax.Array
    lengths: jax.Array
    terminated: jax.Array  # 1 where the episode ended by termination, 0 where by the step cap
    info: dict  # name -> the sum over the episode's steps of info[name]


class _Playing(NamedTuple):
    t: jax.Array  # int32 [] steps played
    env_state: object
    alive: jax.Array  # float32 [runs × episodes], 0 once an episode has ended
    totals: Episodes
    key: jax.Array  # the random actions' key


def eval_key(key: jax.Array) -> jax.Array:
    """The key of the evaluation of a training state whose key is `key` (the one the next
    iteration would split). A fold-in, not a split, so the training's own stream is the same with
    evaluation on or off.
    """
    return jax.random.fold_in(key, EVAL_STREAM)


def greedy_action(dist, discrete: bool, low: float, high: float, squash: bool = False) -> jax.Array:
    """The policy's deterministic action: the categorical's argmax, or the Gaussian's mean as the
    env takes it (clipped to [low, high]; with `squash`, its tanh mapped onto the range).
    dist: logits [..., n] or (mean, log_std) [..., d] each."""
    if discrete:
        return jnp.argmax(dist, axis=-1)
    return networks.physics_action(dist[0], low, high, squash)


def random_action(task, key: jax.Array, n: int) -> jax.Array:
    """n actions uniform over the task's actions: [n] ints, or [n, action_size] in the control range."""
    if task.discrete:
        return jax.random.randint(key, (n,), 0, task.action_size)
    return jax.random.uniform(key, (n, task.action_size), minval=task.action_low, maxval=task.action_high)


def play(task, max_steps: int, act: Callable, key: jax.Array, episodes: int, use_random=False,
         sums: tuple[str, ...] = (), run=True, runs: int | None = None) -> Episodes:
    """Play `episodes` episodes of at most `max_steps` steps from the starts split(key, episodes).

    task: an unwrapped task (reset/step, no time limit or auto-reset); act: obs [episodes,
    obs_size] -> actions. use_random (traced bool): uniform random actions instead. sums: names of
    the task's info to total over each episode. run (traced bool): False plays no step (zero
    totals); the loop's trip count is the same for every member of a vmapped batch where `run` is,
    so an evaluation that is not due costs a reset only.
    runs: play that many policies at once from the same starts (and the same random actions):
    act maps obs [runs, episodes, obs_size], and the totals are [runs, episodes]. The same as
    vmapping over runs, as one batch of runs × episodes envs, so it traces in far less time.
    """
    r = runs or 1
    if runs is None:
        spread = per_run = lambda x: x
        act_all = act
    else:  # runs × episodes envs, run-major; each run's episodes start alike
        flat = lambda x: x.reshape((r * episodes,) + x.shape[2:])  # [r, episodes, ...] -> [r × episodes, ...]
        spread = lambda x: flat(jnp.broadcast_to(x, (r,) + x.shape))
        per_run = lambda x: x.reshape((r, episodes) + x.shape[1:])
        act_all = lambda obs: flat(act(per_run(obs)))

    def cond(c: _Playing):
        return run & (c.t < max_steps) & jnp.any(c.alive > 0)

    def body(c: _Playing):
        key, now = jax.random.split(c.key)
        action = jnp.where(use_random, spread(random_action(task, now, episodes)), act_all(c.env_state.obs))
        s = jax.vmap(task.step)(c.env_state, action)
        live = c.alive > 0  # a finished episode's later steps may be NaN
        add = lambda total, x: total + jnp.where(live, x, 0.0)
        totals = c.totals._replace(
            returns=add(c.totals.returns, s.reward), lengths=c.totals.lengths + c.alive,
            terminated=add(c.totals.terminated, s.termination),
            info={k: add(v, s.info[k]) for k, v in c.totals.info.items()})
        return _Playing(c.t + 1, s, c.alive * (1 - s.termination), totals, key)

    s = jax.tree.map(spread, jax.vmap(task.reset)(jax.random.split(key, episodes)))
    zeros = jnp.zeros((r * episodes,), jnp.float32)
    totals = Episodes(zeros, zeros, zeros, {k: zeros for k in sums})
    start = _Playing(jnp.zeros((), jnp.int32), s, zeros + 1, totals, jax.random.fold_in(key, 1))
    return jax.tree.map(per_run, jax.lax.while_loop(cond, body, start).totals)
