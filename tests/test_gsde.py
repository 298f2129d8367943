"""gSDE (`Config.sde_every`) and `HParams.log_std_init`: the noise's Gaussian against NumPy and
SciPy, the rollout's schedule of noise weights, the defaults' program unchanged, bad values
refused before compiling."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.stats

import envs
from experiments import plan as planning
from ppo_jax import Config, HParams, make_trainer, networks
from ppo_jax.networks import Networks
from ppo_jax.rollout import rollout


def test_sde_log_std_by_hand():
    z = jnp.array([[0.5, -1.0, 2.0]])
    sigma = np.array([[0.1, 1.0], [0.2, 0.5], [0.3, 2.0]])
    # Σ_l z_l²σ_ld²: 0.25·0.01 + 1·0.04 + 4·0.09 = 0.4025 and 0.25·1 + 1·0.25 + 4·4 = 16.5
    got = networks.sde_log_std(z, jnp.log(jnp.asarray(sigma, jnp.float32)))
    np.testing.assert_allclose(got, 0.5 * np.log(np.array([[0.4025, 16.5]]) + networks.SDE_EPS), rtol=1e-6)


@pytest.fixture(scope="module")
def sde_case():
    """A gSDE actor (obs 3 -> tanh 5 -> 2 actions), its params with a random log σ [5, 2],
    4 observations and 4 noise-weight matrices [5, 2]."""
    nets = Networks((5,), 2, discrete=False, shared=False, sde=True)
    hp = HParams.make(log_std_init=-0.5)
    params = nets.init(jax.random.key(0), jnp.zeros((3,)), hp)
    rng = np.random.default_rng(0)
    params["actor"]["log_std"] = jnp.asarray(rng.normal(-0.5, 0.3, (5, 2)), jnp.float32)
    obs = jnp.asarray(rng.normal(size=(4, 3)), jnp.float32)
    weights = jnp.asarray(rng.normal(size=(4, 5, 2)), jnp.float32)
    return nets, hp, params, obs, weights


def _numpy_actor(params, obs):
    """The actor by hand in float64: (mean [B, 2], features [B, 5])."""
    layers = {k: {n: np.asarray(v, np.float64) for n, v in d.items()}
              for k, d in params["actor"]["params"].items()}
    h = np.tanh(np.asarray(obs, np.float64) @ layers["Dense_0"]["kernel"] + layers["Dense_0"]["bias"])
    return h @ layers["Dense_1"]["kernel"] + layers["Dense_1"]["bias"], h


def test_explore_noise_and_log_prob_against_scipy(sde_case):
    nets, hp, params, obs, weights = sde_case
    (mean, log_std), noise = nets.explore(params, obs, hp, weights)
    ref_mean, h = _numpy_actor(params, obs)
    sigma = np.exp(np.asarray(params["actor"]["log_std"], np.float64))
    ref_noise = np.einsum("bl,bld->bd", h, np.asarray(weights, np.float64) * sigma)
    ref_sd = np.sqrt(h**2 @ sigma**2 + networks.SDE_EPS)
    np.testing.assert_allclose(mean, ref_mean, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(noise, ref_noise, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(np.exp(log_std), ref_sd, rtol=1e-5)
    action = mean + noise
    ref_logp = scipy.stats.norm.logpdf(np.asarray(action, np.float64), ref_mean, ref_sd).sum(-1)
    np.testing.assert_allclose(networks.log_prob((mean, log_std), action, False), ref_logp, rtol=1e-5)
    ref_entropy = scipy.stats.norm.entropy(scale=ref_sd).sum(-1)
    np.testing.assert_allclose(networks.entropy((mean, log_std), False), ref_entropy, rtol=1e-5)
    # policy() is explore()'s distribution, so the loss sees what the rollout sampled from
    for a, b in zip(nets.policy(params, obs, hp), (mean, log_std)):
        np.testing.assert_array_equal(a, b)


def test_noise_over_weight_draws_has_the_induced_std(sde_case):
    nets, hp, params, obs, _ = sde_case
    n = 20_000
    weights = jax.random.normal(jax.random.key(1), (n, 5, 2))
    _, noise = jax.vmap(lambda w: nets.explore(params, obs[:1], hp, w[None]))(weights)
    _, log_std = nets.policy(params, obs[:1], hp)
    noise = np.asarray(noise)[:, 0]  # [n, 2]
    np.testing.assert_allclose(noise.std(axis=0), np.exp(log_std[0]), rtol=0.03)
    assert np.all(np.abs(noise.mean(axis=0)) < 4 * np.exp(log_std[0]) / np.sqrt(n))


def test_gsde_gradient_reaches_log_sigma_not_the_features(sde_case):
    nets, hp, params, obs, weights = sde_case
    (mean, _), noise = nets.explore(params, obs, hp, weights)
    action = jax.lax.stop_gradient(mean + noise)

    def std_part(p):  # the log-prob with the mean held fixed: only the std term is left
        _, log_std = nets.policy(p, obs, hp)
        return networks.log_prob((jax.lax.stop_gradient(mean), log_std), action, False).sum()

    grads = jax.grad(std_part)(params)
    assert float(jnp.abs(grads["actor"]["log_std"]).sum()) > 0
    assert float(jnp.abs(grads["actor"]["params"]["Dense_0"]["kernel"]).sum()) == 0


def test_rollout_redraws_the_weights_every_sde_every_steps():
    env = envs.make("mountaincar_continuous")
    state = jax.vmap(env.reset)(jax.random.split(jax.random.key(0), 2))

    def reveal(obs, weights):  # the noise is the weights themselves: zero mean, any std
        zeros = jnp.zeros((obs.shape[0], 1))
        return (zeros, zeros), weights[:, 0, :]

    _, traj = rollout(env, reveal, state, jnp.zeros((2,)), jax.random.key(1), 7, 0.99,
                      sde_every=3, sde_shape=(1, 1))
    a = np.asarray(traj.action[..., 0])  # [7, 2]
    for window in (a[0:3], a[3:6]):
        np.testing.assert_array_equal(window, np.broadcast_to(window[0], window.shape))
    assert len({float(a[0, 0]), float(a[3, 0]), float(a[6, 0])}) == 3
    assert a[0, 0] != a[0, 1]  # one matrix per env


def test_log_std_init_sets_the_initial_log_std():
    hp = HParams.make(log_std_init=-1.5)
    for sde, shape in ((False, (1,)), (True, (16, 1))):
        nets = Networks((16, 16), 1, discrete=False, shared=False, sde=sde)
        log_std = nets.init(jax.random.key(0), jnp.zeros((2,)), hp)["actor"]["log_std"]
        np.testing.assert_array_equal(log_std, np.full(shape, -1.5, np.float32))
    shared = Networks((8,), 1, discrete=False, shared=True, sde=True)
    assert shared.init(jax.random.key(0), jnp.zeros((2,)), hp)["actor"]["log_std"].shape == (8, 1)


# A tiny Pendulum program's metrics from key 0 with the default HParams, recorded (float.hex)
# on jax 0.10.2's CPU backend before gSDE and log_std_init existed. Compared to float rounding:
# other CPUs vectorize reductions and sin/cos differently (an AMD EPYC with AVX-512 gives 1e-7
# relative in mean_reward and grad_norm; the policy loss and KL, means that nearly cancel, move by
# 9e-8 and 3e-11 absolute).
BEFORE = {
    "mean_reward": ["-0x1.0834820000000p+2", "-0x1.0544700000000p+3"],
    "policy_loss": ["-0x1.09c4e00000000p-12", "-0x1.4114000000000p-18"],
    "value_loss": ["0x1.206a680000000p+8", "0x1.554c540000000p+9"],
    "entropy": ["0x1.6b5c5a0000000p+0", "0x1.6b932c0000000p+0"],
    "approx_kl_k3": ["0x1.17ce4e0000000p-19", "0x1.4a6ac00000000p-24"],
    "grad_norm": ["0x1.3067940000000p+4", "0x1.06a07e0000000p+5"],
}
TINY_PENDULUM = Config(env="pendulum", num_envs=4, num_steps=8, num_minibatches=2, num_epochs=2,
                       total_env_steps=4 * 8 * 2, hidden_sizes=(16, 16))


@pytest.mark.skipif(jax.__version__ != "0.10.2" or jax.default_backend() != "cpu",
                    reason="the reference was recorded on jax 0.10.2's CPU backend")
def test_defaults_train_as_before():
    assert float(HParams.make().log_std_init) == 0 and Config().sde_every == 0
    _, metrics = jax.jit(make_trainer(TINY_PENDULUM).train)(jax.random.key(0), HParams.make())
    near_zero = {"policy_loss": 1e-6, "approx_kl_k3": 1e-9}  # absolute tolerances where |x| is tiny
    for name, values in BEFORE.items():
        np.testing.assert_allclose(np.asarray(metrics[name], np.float64), [float.fromhex(v) for v in values],
                                   rtol=1e-5, atol=near_zero.get(name, 0.0), err_msg=name)


def test_tiny_gsde_program_trains():
    config = TINY_PENDULUM.replace(sde_every=3)
    state, metrics = jax.jit(make_trainer(config).train)(jax.random.key(0), HParams.make(log_std_init=-1.0))
    assert state.params["actor"]["log_std"].shape == (16, 1)
    for name, value in metrics.items():
        if name not in ("episode_return", "episode_length"):  # NaN: no 200-step episode ends in 16 steps
            assert np.all(np.isfinite(value)), name
    assert float(metrics["approx_kl_k3"][0]) > 0


@pytest.mark.parametrize("make, match", [
    (lambda: Config(sde_every=-1).validate(), r"Config\.sde_every must be a whole number >= 0, got -1"),
    (lambda: Config(sde_every=2.5).validate(), r"Config\.sde_every must be a whole number >= 0, got 2\.5"),
    (lambda: Config(sde_every=True).validate(), r"Config\.sde_every must be a whole number >= 0, got True"),
    (lambda: make_trainer(Config(env="cartpole", sde_every=4)), r"gSDE .* needs a continuous action space"),
    (lambda: HParams.make(log_std_init=np.inf).validate(), r"HParams\.log_std_init=inf is not allowed"),
    (lambda: HParams.make(log_std_init=np.nan).validate(), r"HParams\.log_std_init=nan is not allowed"),
    (lambda: planning.plan("classic", preset="tiny", config={"sde_every": -3}), r"sde_every"),
])
def test_bad_values_are_refused(make, match):
    with pytest.raises(ValueError, match=match):
        make()
