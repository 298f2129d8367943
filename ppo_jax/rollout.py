"""Acting: a `lax.scan` over env steps, every env stepped at once by `jax.vmap`."""
from __future__ import annotations

import jax
import jax.numpy as jnp

from ppo_jax import networks
from ppo_jax.types import Transition


def rollout(env, policy_fn, env_state, returns, key, num_steps: int, gamma, axis_name: str | None = None,
            sde_every: int = 0, sde_shape: tuple[int, int] | None = None, squash: bool = False):
    """Run the policy for `num_steps` steps of every env.

    policy_fn: raw obs [B, obs_size] -> distribution parameters. returns: float32 [B], each
    env's running discounted return (for reward scaling), reset at episode ends.
    Returns ((env_state, returns), Transition [T, B]). The policy's sample is stored; the
    physics gets it clipped to the action range, or with `squash` its tanh mapped onto the range
    (`networks.physics_action`). `env` is an `EpisodeWrapper`:
    each env's next episode start is redrawn once here (`refresh`), not at every step.
    With `axis_name`, the envs are this device's share along that mesh axis and the actions
    are the share of those one device draws for all envs (`networks.sample`).
    sde_every > 0 (gSDE): policy_fn is (obs, weights [B, *sde_shape]) -> (dist, noise [B, d])
    (`Networks.explore`); the standard-normal weights are drawn at the rollout's start and
    again every sde_every steps, and the action is the mean + noise.
    """
    step_env = jax.vmap(env.step)
    env_state = jax.vmap(env.refresh)(env_state)
    rows = returns.shape[0]

    def act(obs, weights, i, step_key):
        if not sde_every:
            dist = policy_fn(obs)
            return dist, networks.sample(dist, step_key, env.discrete, axis_name), weights
        fresh = networks.sde_weights(step_key, rows, sde_shape, axis_name)
        weights = jnp.where(i % sde_every == 0, fresh, weights)
        dist, noise = policy_fn(obs, weights)
        return dist, dist[0] + noise, weights

    def one_step(carry, xs):
        env_state, returns, weights = carry
        i, step_key = xs
        dist, action, weights = act(env_state.obs, weights, i, step_key)
        log_prob = networks.log_prob(dist, action, env.discrete)
        physics_action = action if env.discrete else networks.physics_action(
            action, env.action_low, env.action_high, squash)
        nxt = step_env(env_state, physics_action)
        returns = returns * gamma + nxt.reward
        info = nxt.info
        t = Transition(obs=env_state.obs, action=action, log_prob=log_prob, dist=dist, reward=nxt.reward,
                       disc_return=returns, termination=nxt.termination, truncation=nxt.truncation,
                       final_obs=info["final_obs"], done_return=info["done_return"],
                       done_length=info["done_length"])
        done = jnp.maximum(nxt.termination, nxt.truncation)
        return (nxt, returns * (1.0 - done), weights), t

    weights = jnp.zeros((rows, *sde_shape), jnp.float32) if sde_every else None
    (env_state, returns, _), traj = jax.lax.scan(
        one_step, (env_state, returns, weights), (jnp.arange(num_steps), jax.random.split(key, num_steps)))
    return (env_state, returns), traj
