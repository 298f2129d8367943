"""Acting: a `lax.scan` over env steps, every env stepped at once by `jax.vmap`."""
from __future__ import annotations

import jax
import jax.numpy as jnp

from ppo_jax import networks
from ppo_jax.types import Transition


def rollout(env, policy_fn, env_state, returns, key, num_steps: int, gamma, axis_name: str | None = None):
    """Run the policy for `num_steps` steps of every env.

    policy_fn: raw obs [B, obs_size] -> distribution parameters. returns: float32 [B], each
    env's running discounted return (for reward scaling), reset at episode ends.
    Returns ((env_state, returns), Transition [T, B]). The policy's unclipped sample is
    stored; the physics gets it clipped to the action range. `env` is an `EpisodeWrapper`:
    each env's next episode start is redrawn once here (`refresh`), not at every step.
    With `axis_name`, the envs are this device's share along that mesh axis and the actions
    are the share of those one device draws for all envs (`networks.sample`).
    """
    step_env = jax.vmap(env.step)
    env_state = jax.vmap(env.refresh)(env_state)

    def one_step(carry, step_key):
        env_state, returns = carry
        dist = policy_fn(env_state.obs)
        action = networks.sample(dist, step_key, env.discrete, axis_name)
        log_prob = networks.log_prob(dist, action, env.discrete)
        physics_action = action if env.discrete else jnp.clip(action, env.action_low, env.action_high)
        nxt = step_env(env_state, physics_action)
        returns = returns * gamma + nxt.reward
        info = nxt.info
        t = Transition(obs=env_state.obs, action=action, log_prob=log_prob, dist=dist, reward=nxt.reward,
                       disc_return=returns, termination=nxt.termination, truncation=nxt.truncation,
                       final_obs=info["final_obs"], done_return=info["done_return"],
                       done_length=info["done_length"])
        done = jnp.maximum(nxt.termination, nxt.truncation)
        return (nxt, returns * (1.0 - done)), t

    return jax.lax.scan(one_step, (env_state, returns), jax.random.split(key, num_steps))
