"""Generalized advantage estimation by a reverse `lax.scan`."""
from __future__ import annotations

import jax
import jax.numpy as jnp


def gae(rewards, values, next_values, terminations, truncations, gamma, lam, trunc_bootstrap=1.0,
        next_target=0.0):
    """Advantages and value targets; every input and output is float32 [T, B], time-major.

    δ_t = r_t + γ(1 − term_t)·next_v_t − v_t and A_t = δ_t + γλ(1 − done_t)·A_{t+1}, with
    done = term or trunc. `next_values[t]` is V of the observation reached at step t: the next
    observation, or the final one of a truncated episode (so it is bootstrapped). The targets are
    A + v, the λ-returns. Two traced switches give Brax PPO's forms:
      trunc_bootstrap 0: a truncated step's δ is 0, so its advantage is 0 and its target its value;
      next_target 1: the advantage is r_t + γ(1 − term_t)·target_{t+1} − v_t, from the next step's
        λ-return (IMPALA's form), = A_t + γ(1 − λ)(1 − done_t)·A_{t+1}; the targets are unchanged.
    Returns (advantages, value_targets).
    """
    dones = jnp.maximum(terminations, truncations)
    deltas = rewards + gamma * (1.0 - terminations) * next_values - values
    cut = (truncations > 0) & (terminations == 0)
    deltas = jnp.where(cut, trunc_bootstrap * deltas, deltas)

    def back(next_adv, xs):
        delta, done = xs
        adv = delta + gamma * lam * (1.0 - done) * next_adv
        return adv, adv

    _, lambda_adv = jax.lax.scan(back, jnp.zeros_like(deltas[0]), (deltas, dones), reverse=True)
    next_adv = jnp.concatenate([lambda_adv[1:], jnp.zeros_like(lambda_adv[:1])])  # 0 after the last step
    advantages = lambda_adv + next_target * (1.0 - lam) * gamma * (1.0 - dones) * next_adv
    return advantages, lambda_adv + values
