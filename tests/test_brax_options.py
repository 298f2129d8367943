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


def test_obs_stats_first_gives_the_losses_the_statistics_updated_with_the_rollout(monkeypatch):
    """obs_stats_first=1 (Brax PPO's order): the losses' observations are the rollout's normalized
    by the statistics merged with that rollout, not by those that acted; obs_clip bounds them."""
    from ppo_jax import Config, inner, make_trainer

    seen = []
    real = inner.inner_update

    def spy(loss_fn, txs, params, opt_state, batch, *args, **kwargs):
        jax.debug.callback(lambda obs: seen.append(np.asarray(obs, np.float64)), batch.obs)
        return real(loss_fn, txs, params, opt_state, batch, *args, **kwargs)

    monkeypatch.setattr(inner, "inner_update", spy)
    trainer = make_trainer(Config(env="cartpole", num_envs=4, num_steps=8, num_minibatches=2, num_epochs=2,
                                  total_env_steps=64, hidden_sizes=(16, 16)))
    step = jax.jit(trainer.step)
    base = dict(norm_obs=1.0, anneal_lr=0.0)
    state = trainer.init(jax.random.key(0), HParams.make(**base))
    runs = {}
    for name, hp in (("acted", {}), ("first", {"obs_stats_first": 1.0}),
                     ("clipped", {"obs_stats_first": 1.0, "obs_clip": 0.5})):
        runs[name] = step(state, HParams.make(**base, **hp))
        jax.block_until_ready(runs[name])
    acted, first, clipped = seen
    # the first rollout acted with the initial statistics (mean 0, var 1): its raw observations
    assert np.abs(acted).max() < 10
    # merged with the prior the statistics start from: weight 1e-4, mean 0, variance 1 (float64)
    n = acted.shape[0]
    mean = acted.sum(axis=0) / (1e-4 + n)
    var = (1e-4 * (1.0 + mean**2) + ((acted - mean) ** 2).sum(axis=0)) / (1e-4 + n)
    expected = (acted - mean) / np.sqrt(var + 1e-8)
    np.testing.assert_allclose(first, expected, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(clipped, np.clip(expected, -0.5, 0.5), rtol=1e-5, atol=1e-6)
    assert np.mean(np.abs(clipped) == 0.5) > 0.1 and np.abs(first).max() > 1.0
    # the statistics carried on are the same either way; the update that uses them is not
    np.testing.assert_array_equal(runs["first"][0].obs_stats.var, runs["acted"][0].obs_stats.var)
    assert not np.allclose(runs["first"][1]["policy_loss"], runs["acted"][1]["policy_loss"])


def test_obs_stats_first_changes_nothing_without_observation_normalization(tiny_trainer, tiny_run):
    hp = HParams.make(norm_obs=0.0)
    state = tiny_trainer.init(jax.random.key(0), hp)
    _, plain = tiny_run(state, hp, 2)
    _, first = tiny_run(state, hp.replace(obs_stats_first=jnp.float32(1.0), obs_clip=jnp.float32(0.1)), 2)
    for k in plain:
        np.testing.assert_array_equal(plain[k], first[k], err_msg=k)
