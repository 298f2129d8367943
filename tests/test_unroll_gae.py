"""Brax PPO's advantage (`Config.gae_unroll`): GAE recomputed in the loss over short unrolls.

A numpy loop of the unroll recursion as the reference, the cut into unrolls by hand, the
equivalence with the once-per-iteration GAE where the two must agree (one unroll per env, one
minibatch step), the refusals, and learning on Pendulum.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from ppo_jax import Config, HParams, advantages, make_train, make_trainer, multi_device
from ppo_jax.inner import unroll_gae
from ppo_jax.train import cut_unrolls
from ppo_jax.types import Unrolls

T, B = 12, 3
GAMMA, LAM = 0.9, 0.8


def _columns(seed=0):
    """Time-major [T, B] columns with terminations and truncations inside and at unroll ends."""
    rng = np.random.default_rng(seed)
    term, trunc = np.zeros((T, B), np.float32), np.zeros((T, B), np.float32)
    term[5, 0] = term[3, 2] = 1.0  # inside a 4-step unroll
    trunc[6, 1] = trunc[2, 2] = 1.0  # inside
    trunc[7, 0] = 1.0  # at an unroll's last step (t = 7 with U = 4)
    f = lambda *s: rng.normal(size=s).astype(np.float32)
    return dict(obs=f(T, B, 2), action=f(T, B, 1), log_prob=f(T, B), dist=(f(T, B, 1), f(T, B, 1)),
                value=f(T, B), reward=f(T, B), termination=term, truncation=trunc,
                final_value=f(T, B), boot_obs=f(T, B, 2))


def _reference(c, length, boot):
    """Advantages [B, T] by a loop over each env's unrolls; boot[b, k] the bootstrap of unroll k."""
    v, r, term, trunc, final = c["value"], c["reward"], c["termination"], c["truncation"], c["final_value"]
    adv = np.zeros((B, T))
    for b in range(B):
        for k in range(T // length):
            a = 0.0
            for t in reversed(range(k * length, (k + 1) * length)):
                last = t == (k + 1) * length - 1
                next_v = boot[b, k] if last else final[t, b] if trunc[t, b] else v[t + 1, b]
                done = max(term[t, b], trunc[t, b])
                a = r[t, b] + GAMMA * (1 - term[t, b]) * next_v - v[t, b] + GAMMA * LAM * (1 - done) * a
                adv[b, t] = a
    return adv


@pytest.mark.parametrize("length", [4, T])
def test_unroll_gae_matches_a_loop(length):
    c = _columns()
    u = cut_unrolls(Unrolls(**{k: jnp.asarray(v) if not isinstance(v, tuple) else tuple(map(jnp.asarray, v))
                               for k, v in c.items()}), length)
    n = B * T // length
    boot = np.arange(n, dtype=np.float32).reshape(B, T // length) / 10  # any current-critic values
    hp = HParams.make(gamma=GAMMA, gae_lambda=LAM)
    values, batch = unroll_gae(u.value, jnp.asarray(boot.reshape(-1)), u, hp)
    want = _reference(c, length, boot)
    np.testing.assert_allclose(np.asarray(batch.advantage), want.reshape(-1), rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(np.asarray(batch.target), (want + c["value"].T).reshape(-1), rtol=1e-5, atol=1e-5)
    np.testing.assert_array_equal(np.asarray(values), c["value"].T.reshape(-1))
    if length == T:  # one unroll per env: the whole rollout's GAE, bootstrapped at its end
        next_v = np.concatenate([c["value"][1:], boot.T], 0)
        next_v = np.where(c["truncation"] > 0, c["final_value"], next_v)
        next_v[-1] = boot[:, 0]
        whole, _ = advantages.gae(c["reward"], c["value"], next_v, c["termination"], c["truncation"], GAMMA, LAM)
        np.testing.assert_allclose(np.asarray(batch.advantage), np.asarray(whole).T.reshape(-1), rtol=1e-5, atol=1e-5)
        # Brax PPO's advantage form and dropped truncations reach the loss's GAE too
        brax_hp = HParams.make(gamma=GAMMA, gae_lambda=LAM, next_target=1.0, trunc_bootstrap=0.0)
        _, brax = unroll_gae(u.value, jnp.asarray(boot.reshape(-1)), u, brax_hp)
        adv, target = advantages.gae(c["reward"], c["value"], next_v, c["termination"], c["truncation"], GAMMA, LAM,
                                     trunc_bootstrap=0.0, next_target=1.0)
        np.testing.assert_allclose(np.asarray(brax.advantage), np.asarray(adv).T.reshape(-1), rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose(np.asarray(brax.target), np.asarray(target).T.reshape(-1), rtol=1e-5, atol=1e-5)
        assert not np.allclose(np.asarray(brax.advantage), np.asarray(batch.advantage))


def test_cut_unrolls_keeps_one_env_and_consecutive_steps():
    t_idx, b_idx = np.meshgrid(np.arange(T), np.arange(B), indexing="ij")
    code = (100 * b_idx + t_idx).astype(np.float32)  # env b, step t
    c = _columns()
    c["value"] = code
    c["boot_obs"] = np.stack([code, -code], -1)
    u = cut_unrolls(Unrolls(**c), 4)
    assert u.value.shape == (B * T // 4, 4) and u.obs.shape == (B * T // 4, 4, 2) and u.boot_obs.shape == (9, 2)
    want = np.array([[100 * b + 4 * k + i for i in range(4)] for b in range(B) for k in range(T // 4)])
    np.testing.assert_array_equal(np.asarray(u.value), want)
    np.testing.assert_array_equal(np.asarray(u.boot_obs[:, 0]), want[:, -1])  # reached after the last step
    assert u.dist[0].shape == (9, 4, 1)


SMALL = Config(env="pendulum", num_envs=4, num_steps=8, num_minibatches=1, num_epochs=1,
               total_env_steps=4 * 8, hidden_sizes=(16, 16), max_episode_steps=6)


def test_one_unroll_per_env_and_one_step_equals_the_iteration_gae():
    """With U = num_steps and one minibatch step the critic in the loss is the rollout's, so the
    advantages, and hence the update, are the once-per-iteration GAE's (6-step episodes put
    truncations inside the unrolls)."""
    hp = HParams.make(norm_obs=1.0, scale_reward=1.0, lr=1e-2, lr_critic=1e-2)
    key = jax.random.key(4)
    out = {}
    for u in (0, SMALL.num_steps):
        trainer = make_trainer(SMALL.replace(gae_unroll=u))
        state = trainer.init(key, hp)
        out[u] = jax.jit(trainer.step)(state, hp)
    (s0, m0), (s1, m1) = out[0], out[SMALL.num_steps]
    assert float(m0["episodes"]) > 0
    for a, b in zip(jax.tree.leaves(s0.params), jax.tree.leaves(s1.params)):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-4, atol=1e-6)
    for k in ("policy_loss", "value_loss", "entropy", "kl"):
        np.testing.assert_allclose(float(m0[k]), float(m1[k]), rtol=1e-4, atol=1e-6)
    # with more minibatch steps the critic moves between them, and the updates part
    trainer = make_trainer(SMALL.replace(gae_unroll=2, num_minibatches=4, num_epochs=2))
    moved = jax.jit(trainer.step)(trainer.init(key, hp), hp)[0].params
    trainer = make_trainer(SMALL.replace(num_minibatches=4, num_epochs=2))
    whole = jax.jit(trainer.step)(trainer.init(key, hp), hp)[0].params
    assert not all(np.allclose(a, b) for a, b in zip(jax.tree.leaves(moved), jax.tree.leaves(whole)))


@pytest.mark.parametrize("changes, words", [
    (dict(gae_unroll=3), "must divide num_steps=8"),
    (dict(gae_unroll=8, num_minibatches=8), "a multiple of 8 unrolls"),
    (dict(gae_unroll=-1), "whole number >= 0"),
    (dict(gae_unroll=True), "whole number >= 0"),
    (dict(gae_unroll=4, robust_grads=True), "robust_grads or tail_every"),
    (dict(gae_unroll=4, tail_every=1, tail_samples=8), "robust_grads or tail_every"),
])
def test_bad_unrolls_are_refused(changes, words):
    with pytest.raises(ValueError, match=words):
        Config(**{**dict(env="pendulum", num_envs=4, num_steps=8, num_minibatches=4, total_env_steps=64),
                  **changes}).validate()


def test_unrolls_over_devices_are_checked():
    cfg = Config(env="pendulum", num_envs=8, num_steps=8, num_minibatches=4, total_env_steps=64, gae_unroll=4)
    multi_device.check(cfg, 2)  # 32 steps a device, 8 unrolls, 4 minibatches of 2
    with pytest.raises(ValueError, match="per-device 8 unrolls"):
        multi_device.check(cfg.replace(num_minibatches=16), 2)


# Seeds 0-3 (jax.random.key(i)) end at -426, -195, -277 and -237 (each the mean of its last 5
# finished episodes) after 100k steps with jax 0.10.2's CPU numerics; a random policy scores about
# -1200. The seeds spread by over 200, so the test asserts on the mean over the four, not on one.
PENDULUM_THRESHOLD = -400.0


@pytest.mark.slow
def test_pendulum_learns_with_unroll_gae():
    cfg = Config(env="pendulum", num_envs=16, num_steps=128, total_env_steps=100_000, gae_unroll=16)
    train = jax.jit(jax.vmap(make_train(cfg), in_axes=(0, None)))
    _, metrics = train(jax.vmap(jax.random.key)(jnp.arange(4)), HParams.make(lr=1e-3, lr_critic=1e-3, gamma=0.95))
    returns = np.asarray(metrics["episode_return"])  # [seeds, iterations]
    finals = [np.mean(r[np.isfinite(r)][-5:]) for r in returns]
    assert np.mean(finals) > PENDULUM_THRESHOLD, finals
