"""The adapter for Brax's own MJX tasks (`brax_*`), which the GPU benchmarks compare with."""
import jax
import jax.numpy as jnp
import numpy as np

import envs


def test_brax_hopper_adapter():
    env = envs.make("brax_hopper")
    # Brax's Hopper observes qpos without the root's x (5 values) and qvel (6); 3 actuators.
    assert (env.observation_size, env.action_size, env.max_episode_steps) == (11, 3, 1000)
    keys = jax.random.split(jax.random.key(0), 2)

    @jax.jit
    def reset_and_step(keys):
        state = jax.vmap(env.reset)(keys)
        return jax.vmap(env.step)(state, jnp.full((2, env.action_size), 0.5))

    state = reset_and_step(keys)
    assert state.obs.shape == (2, env.observation_size) and state.obs.dtype == jnp.float32
    assert state.reward.dtype == jnp.float32 and state.termination.dtype == jnp.float32
    assert np.all(np.isfinite(np.asarray(state.obs))) and not np.any(np.asarray(state.truncation))
