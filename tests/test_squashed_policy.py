"""The tanh-squashed Gaussian policy (`Config.action_dist="tanh_gaussian"`, Brax PPO's): its
Jacobian term, its entropy estimate against numerical integration, the action mapping, the
state-dependent std, the loss's recovered noise, the config checks, and learning Pendulum."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import integrate, stats

from ppo_jax import Config, HParams, evaluation, losses, make_train, make_trainer, networks
from ppo_jax.types import Batch


def test_tanh_log_det_is_log_one_minus_tanh_squared_and_finite_far_out():
    u = jnp.linspace(-3.0, 3.0, 13)
    np.testing.assert_allclose(networks.tanh_log_det(u), np.log1p(-np.tanh(np.asarray(u, np.float64)) ** 2),
                               rtol=1e-5, atol=1e-6)
    # where tanh² rounds to 1 in float32 the direct formula is -inf; by hand 2(log 2 − |u|) for large |u|
    far = networks.tanh_log_det(jnp.array([-40.0, 40.0]))
    np.testing.assert_allclose(far, 2 * (np.log(2) - 40.0), rtol=1e-6)


def _entropy_by_quadrature(mean, std):
    """H(tanh(U)), U ~ N(mean, std²), 1-D: H(U) + E[log(1 − tanh²U)] by numerical integration,
    with log(1 − tanh²u) = −2·log cosh u."""
    log_cosh = lambda u: np.logaddexp(u, -u) - np.log(2)
    jac = integrate.quad(lambda u: stats.norm.pdf(u, mean, std) * -2 * log_cosh(u),
                         mean - 12 * std, mean + 12 * std, limit=200)[0]
    return stats.norm.entropy(mean, std) + jac


@pytest.mark.parametrize("mean, std", [(0.0, 0.5), (1.5, 1.0), (-0.5, 3.0)])
def test_squashed_entropy_estimate_is_unbiased(mean, std):
    noise = jax.random.normal(jax.random.key(0), (200_000, 1))
    dist = (jnp.full((1,), mean), jnp.full((1,), np.log(std)))
    est = np.asarray(networks.squashed_entropy(dist, noise), np.float64)
    se = est.std() / np.sqrt(est.size)
    assert abs(est.mean() - _entropy_by_quadrature(mean, std)) < 4 * se + 1e-4


def test_squashed_entropy_is_bounded_where_the_gaussians_grows():
    """A squashed action on (−1, 1) has at most the uniform's entropy, log 2 per dimension, so
    a wider std stops paying: the entropy bonus cannot drive the std up without end."""
    noise = jax.random.normal(jax.random.key(1), (100_000, 2))
    est = [float(jnp.mean(networks.squashed_entropy((jnp.zeros(2), jnp.full(2, np.log(s))), noise)))
           for s in (0.3, 1.0, 3.0, 30.0)]
    assert all(e < 2 * np.log(2) for e in est)
    assert est[1] > est[0] and est[3] < est[2]  # rises, then falls as the mass piles at ±1
    gaussian = [float(networks.entropy((jnp.zeros(2), jnp.full(2, np.log(s))), False)) for s in (3.0, 30.0)]
    assert gaussian[1] > gaussian[0]


def test_physics_action_maps_tanh_onto_the_range_or_clips():
    low, high = jnp.array([-2.0, 0.0]), jnp.array([2.0, 1.0])
    u = jnp.array([[0.0, 0.0], [50.0, -50.0], [0.5, 1.0]])
    squashed = networks.physics_action(u, low, high, True)
    np.testing.assert_allclose(squashed[0], [0.0, 0.5], atol=1e-7)  # the middle of each range
    np.testing.assert_allclose(squashed[1], [2.0, 0.0], atol=1e-6)  # the ends
    np.testing.assert_allclose(squashed[2], [2 * np.tanh(0.5), (np.tanh(1.0) + 1) / 2], rtol=1e-6)
    np.testing.assert_array_equal(networks.physics_action(u, low, high, False), jnp.clip(u, low, high))
    dist = (u, jnp.zeros_like(u))
    np.testing.assert_array_equal(evaluation.greedy_action(dist, False, low, high, True), squashed)


def test_the_std_depends_on_the_state_and_has_a_floor():
    nets = networks.Networks((16,), 3, discrete=False, shared=False, squash=True)
    hp = HParams.make()
    params = nets.init(jax.random.key(0), jnp.zeros(4), hp)
    assert "log_std" not in params["actor"]  # the std is the head's second half
    # a head whose std half is very negative: softplus underflows and the floor holds
    params["actor"]["params"]["Dense_1"]["bias"] = params["actor"]["params"]["Dense_1"]["bias"].at[3:].set(-100.0)
    obs = jax.random.normal(jax.random.key(1), (5, 4))
    mean, log_std = nets.policy(params, obs, hp)
    assert mean.shape == log_std.shape == (5, 3)
    np.testing.assert_allclose(np.exp(log_std), networks.MIN_STD, rtol=1e-4)
    params["actor"]["params"]["Dense_1"]["bias"] = params["actor"]["params"]["Dense_1"]["bias"].at[3:].set(0.0)
    _, log_std = nets.policy(params, obs * 10, hp)
    assert np.ptp(np.asarray(log_std), axis=0).min() > 0  # differs across states


def test_the_loss_recovers_the_rollouts_noise_for_its_entropy():
    """With the behaviour policy as the new one, the loss's entropy is the estimate at the very
    noise the rollout drew, and its gradient reaches the std."""
    mean, log_std = jnp.array([[0.3, -1.0], [0.0, 2.0]]), jnp.array([[-0.5, 0.2], [0.1, -1.0]])
    noise = jnp.array([[1.2, -0.3], [-2.0, 0.7]])
    action = mean + jnp.exp(log_std) * noise
    batch = Batch(obs=jnp.zeros((2, 1)), action=action, log_prob=networks.log_prob((mean, log_std), action, False),
                  dist=(mean, log_std), value=jnp.zeros(2), advantage=jnp.array([1.0, -1.0]), target=jnp.zeros(2))
    hp = HParams.make(ent_coef=1.0)
    _, m = losses.ppo_loss((mean, log_std), jnp.zeros(2), batch, hp, 0.0, False, "analytic", squash=True)
    np.testing.assert_allclose(m["entropy"], jnp.mean(networks.squashed_entropy((mean, log_std), noise)), rtol=1e-6)
    grad = jax.grad(lambda s: losses.ppo_loss((mean, s), jnp.zeros(2), batch, hp, 0.0, False, "analytic",
                                              squash=True)[1]["entropy"])(log_std)
    assert np.all(np.isfinite(grad)) and np.any(np.abs(grad) > 1e-3)


def test_bad_settings_are_refused_before_compiling():
    with pytest.raises(ValueError, match="action_dist='tanh'.*not one of"):
        Config(env="pendulum", action_dist="tanh").validate()
    with pytest.raises(ValueError, match="cannot be combined with gSDE"):
        Config(env="pendulum", action_dist="tanh_gaussian", sde_every=4).validate()
    with pytest.raises(ValueError, match="needs a continuous action space"):
        make_trainer(Config(env="cartpole", action_dist="tanh_gaussian"))


@pytest.mark.slow
def test_the_squashed_policy_learns_pendulum():
    # measured: means of the last 5 logged iterations -198, -224 and -199 over seeds 0-2 after
    # 100k steps; the Gaussian policy's test holds -400 at the same settings
    cfg = Config(env="pendulum", num_envs=16, num_steps=128, total_env_steps=100_000, action_dist="tanh_gaussian")
    _, metrics = jax.jit(make_train(cfg))(jax.random.key(0), HParams.make(lr=1e-3, lr_critic=1e-3, gamma=0.95))
    returns = np.asarray(metrics["episode_return"])
    assert np.mean(returns[np.isfinite(returns)][-5:]) > -400.0
