"""Per-sample gradients, GMOM aggregation and the heavy-tail diagnostics inside the training program."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from ppo_jax import Config, HParams, inner, make_trainer, per_sample, stack
from ppo_jax.types import Batch

# 8 envs × 16 steps = 128 samples, 2 minibatches of 64: the paper's per-sample count.
BASE = Config(env="pendulum", num_envs=8, num_steps=16, num_minibatches=2, num_epochs=3,
              total_env_steps=128 * 6, hidden_sizes=(16, 16))
ROBUST = BASE.replace(robust_grads=True, gmom_blocks=8, gmom_iterations=50, tail_every=2, tail_samples=32)
NOCLIP = dict(lr=8e-5, lr_critic=8e-5, vf_coef=2.0, clip_surrogate=0, clip_value=0, clip_grad=0)
VARIANTS = [HParams.make(vf_coef=2.0), HParams.make(**NOCLIP), HParams.make(**NOCLIP, gmom=1),
            HParams.make(vf_coef=2.0, adv_clip=1.0)]


@pytest.fixture(scope="module")
def robust_trainer():
    return make_trainer(ROBUST)


@pytest.fixture(scope="module")
def robust_runs(robust_trainer):
    keys = jax.random.split(jax.random.key(3), len(VARIANTS))
    return jax.jit(jax.vmap(robust_trainer.train))(keys, stack(VARIANTS))


def _batch(n=64, seed=0):
    rng = np.random.default_rng(seed)
    f = lambda *shape: jnp.asarray(rng.standard_normal(shape), jnp.float32)  # noqa: E731
    return Batch(obs=f(n, 3), action=f(n, 1), log_prob=f(n) - 1.0, dist=(f(n, 1), f(n, 1) * 0.1 - 0.5),
                 value=f(n), advantage=f(n) * 3 + 1, target=f(n))


def test_per_sample_gradients_average_to_the_minibatch_gradient(robust_trainer):
    nets = robust_trainer.networks
    loss_fn = inner.make_loss_fn(nets, "analytic")
    params = nets.init(jax.random.key(0), jnp.zeros(3), HParams.make())
    hp = HParams.make(norm_adv=1, clip_value=1, kl_coef=0.5, ent_coef=0.01)
    mb = _batch()
    whole = jax.grad(lambda p: loss_fn(p, mb, hp, hp.kl_coef)[0])(params)
    per = per_sample.grads(loss_fn, params, mb, hp, hp.kl_coef)
    assert jax.tree.leaves(per)[0].shape[0] == 64
    jax.tree.map(lambda a, b: np.testing.assert_allclose(a.mean(0), b, rtol=2e-4, atol=1e-6), per, whole)


@pytest.mark.slow
def test_diagnostics_and_unused_per_sample_gradients_leave_training_unchanged(robust_runs):
    """The runs that do not use GMOM train as without the per-sample machinery, to float32
    rounding: XLA fuses the larger program differently, which moves a sum's last bit. The policy
    loss is a mean of O(1) terms that nearly cancel (|mean| ~ 1e-5), so its rounding is absolute:
    measured up to 3.1e-8."""
    plain = make_trainer(BASE)
    keys = jax.random.split(jax.random.key(3), len(VARIANTS))
    same = np.array([0, 1, 3])  # PPO, PPO-NOCLIP, advantage clipping
    state, ref = jax.jit(jax.vmap(plain.train))(keys[same], stack([VARIANTS[i] for i in same]))
    robust_state, robust_metrics = robust_runs
    jax.tree.map(lambda a, b: np.testing.assert_allclose(np.asarray(a)[same], b, rtol=1e-6, atol=1e-9),
                 robust_state.params, state.params)
    np.testing.assert_array_equal(np.asarray(robust_metrics["env_steps"])[same], ref["env_steps"])
    for name, values in ref.items():
        np.testing.assert_allclose(np.asarray(robust_metrics[name])[same], values, rtol=1e-4,
                                   atol=3e-7 if name == "policy_loss" else 1e-8, err_msg=name)


def test_gmom_changes_the_updates(robust_runs):
    metrics = robust_runs[1]
    assert not np.array_equal(metrics["policy_loss"][1], metrics["policy_loss"][2])


def test_diagnostics_every_second_iteration(robust_runs):
    robust_runs = robust_runs[1]
    on = np.arange(6) % 2 == 0
    for name in ("tail_actor_kurtosis", "tail_critic_kurtosis", "tail_actor_alpha", "tail_critic_gaussian",
                 "tail_actor_kurtosis_e1", "tail_ratio_kurtosis_e2", "tail_adv_neg_kurtosis",
                 "tail_reward_kurtosis", "tail_value_kurtosis"):
        v = np.asarray(robust_runs[name])
        assert np.isfinite(v[:, on]).all() and np.isnan(v[:, ~on]).all(), name
    kurt = np.asarray(robust_runs["tail_actor_kurtosis"])[:, on]
    assert (kurt >= 1).all()  # a fourth standardized moment is at least 1
    gauss = np.asarray(robust_runs["tail_critic_gaussian"])[:, on]
    assert ((gauss >= 0) & (gauss <= 1)).all()
    # on-policy, every likelihood ratio is 1: no spread, so no kurtosis
    assert np.isnan(robust_runs["tail_ratio_kurtosis"]).all()
    # Pendulum's rewards are all negative and the critic starts near 0: no positive advantage yet
    assert np.isnan(robust_runs["tail_adv_pos_kurtosis"]).all()


@pytest.mark.slow
def test_vmapped_variants_equal_their_runs_one_by_one(robust_trainer, robust_runs):
    run = jax.jit(robust_trainer.train)
    keys = jax.random.split(jax.random.key(3), len(VARIANTS))
    for i in (2, 3):
        alone = run(keys[i], VARIANTS[i])[1]
        for name in ("episode_return", "policy_loss", "value_loss", "tail_actor_kurtosis"):
            np.testing.assert_allclose(robust_runs[1][name][i], alone[name], rtol=1e-5, atol=1e-6, err_msg=name)


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="gmom=1 needs per-sample gradients"):
        HParams.make(gmom=1).validate(BASE)
    with pytest.raises(ValueError, match="tail_samples=100"):
        BASE.replace(tail_every=1, tail_samples=100).validate()
    with pytest.raises(ValueError, match="gmom_blocks=0"):
        BASE.replace(robust_grads=True, gmom_blocks=0).validate()
    with pytest.raises(ValueError, match="adv_clip"):
        HParams.make(adv_clip=0.0).validate()


def test_an_unbatched_start_gives_the_same_numbers():
    """`run(state, hp, n, start)` (the runner's call: the schedules' iteration unbatched, so the
    diagnostics and the evaluation that are not due are skipped branches under vmap) gives the
    runs of `train` (where they are selects), in two chunks."""
    keys = jax.random.split(jax.random.key(3), 2)
    hps = stack(VARIANTS[:2])
    trainer = make_trainer(BASE.replace(tail_every=2, tail_samples=32, eval_every=3, eval_envs=2, eval_steps=20))
    run = jax.jit(jax.vmap(trainer.run, in_axes=(0, 0, None, None)), static_argnums=2)
    state = jax.vmap(trainer.init)(keys, hps)
    state, first = run(state, hps, 3, jnp.int32(0))
    state, second = run(state, hps, 3, jnp.int32(3))
    branched = jax.tree.map(lambda a, b: np.concatenate([a, b], axis=1), first, second)
    _, selected = jax.jit(jax.vmap(trainer.train))(keys, hps)
    assert set(branched) == set(selected) and np.isnan(branched["tail_actor_kurtosis"][:, 1]).all()
    assert np.isfinite(branched["tail_actor_kurtosis"][:, 0]).all() and np.isfinite(branched["eval_return"][:, 2]).all()
    for name in selected:
        np.testing.assert_array_equal(branched[name], selected[name], err_msg=name)
