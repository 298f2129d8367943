"""The options that bring the Brax config closer to Brax PPO: SiLU activations and a constant
reward scale (docs/brax_ppo.md)."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from ppo_jax import HParams, normalize
from ppo_jax.networks import Networks


def _dense(p, x):
    return x @ p["kernel"] + p["bias"]


@pytest.mark.parametrize("silu, tanh, act", [(1.0, 1.0, jax.nn.silu), (1.0, 0.0, jax.nn.silu),
                                             (0.0, 1.0, jnp.tanh), (0.0, 0.0, jax.nn.relu)])
def test_the_activation_switches_pick_the_hidden_activation(silu, tanh, act):
    nets = Networks((8, 8), 2, False, False)
    hp = HParams.make(silu=silu, tanh=tanh)
    obs = jax.random.normal(jax.random.key(1), (5, 3))
    params = nets.init(jax.random.key(0), obs[0], hp)
    layers = params["actor"]["params"]
    x = act(_dense(layers["Dense_0"], obs))
    x = act(_dense(layers["Dense_1"], x))
    mean, log_std = nets.policy(params, obs, hp)
    np.testing.assert_allclose(mean, _dense(layers["Dense_2"], x), rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(log_std, np.zeros((5, 2)))


def test_reward_scale_multiplies_the_rewards_after_the_return_scaling():
    stats = normalize.RunningStats(jnp.asarray(10.0), jnp.asarray(0.0), jnp.asarray(4.0))
    r = jnp.array([1.0, -2.0, 100.0])
    np.testing.assert_allclose(normalize.scale_rewards(stats, r, 0.0, 10.0), [10.0, -20.0, 1000.0])
    # r / √4, clipped to ±10, then × 10
    np.testing.assert_allclose(normalize.scale_rewards(stats, r, 1.0, 10.0), [5.0, -10.0, 100.0], rtol=1e-6)


def test_the_new_hyperparameters_are_checked():
    with pytest.raises(ValueError, match="HParams.reward_scale=0 is not allowed; reward_scale must be > 0"):
        HParams.make(reward_scale=0.0).validate()
    with pytest.raises(ValueError, match="HParams.silu=0.5 is not allowed; silu must be 0 or 1"):
        HParams.make(silu=0.5).validate()
