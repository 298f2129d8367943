"""The PPO family (issue 3): adaptive β, KLE-Stop and KLE-Rollback, the masked epoch budget,
the code-level switches and their off formulas, the normalizers, a divergent run inside a
sweep, the shared torso and the KL estimators.

Every training program is compiled once per module: one vmapped sweep holds all the switch
variants (and the adaptive-β, early-stopping and diverging runs), one single-run program
serves as the runs done alone, and the inner-update cases are one vmapped `inner_update`.
"""
from __future__ import annotations

import dataclasses
import re

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest

from experiments import report, stats
from ppo_jax import Config, HParams, advantages, inner, losses, make_trainer, normalize, stack
from ppo_jax.config import KL_ESTIMATORS
from ppo_jax.networks import Networks, log_prob
from ppo_jax.rollout import rollout
from ppo_jax.train import adapt_beta
from ppo_jax.types import Batch

# TINY's sizes (4 envs × 8 steps = 32 samples, 2 minibatches of 16, 4 iterations, a 12-step
# limit) with a budget of 3 epochs, so that stopping after the first one is visible.
FAM = Config(env="cartpole", num_envs=4, num_steps=8, num_minibatches=2, num_epochs=3,
             total_env_steps=4 * 8 * 4, hidden_sizes=(16, 16), max_episode_steps=12)
# lr 1e-2 and ε = 0.05 make the ratio and value clips bite within 3 epochs (clip_frac > 0),
# so turning either clip off changes the run, and make every first epoch's KL ≥ 1e-5.
BASE = dict(epochs=3.0, lr=1e-2, lr_critic=1e-2, clip_eps=0.05)
# Below the KL of every first epoch here (asserted where it matters). At lr 1e-3 the KL of
# an epoch falls to ~1e-6 in later iterations and a first epoch can stay below this target.
TINY_TARGET = 1e-6

# Lane order matters: lanes 0, 1, 2 are the divergence test's three runs.
SWEEP = {
    "base": {},
    # lr 1e4 unclipped is not enough with tanh: it saturates, and the run stays finite (value
    # loss ~1e9, entropy 0); with ReLU the activations grow unbounded and turn NaN at once.
    "diverging": dict(lr=1e4, lr_critic=1e4, clip_grad=0.0, tanh=0.0),
    "norm_obs=1": dict(norm_obs=1.0),
    "norm_adv=0": dict(norm_adv=0.0),
    "scale_reward=1": dict(scale_reward=1.0),
    "clip_value=1": dict(clip_value=1.0),
    "clip_grad=0": dict(clip_grad=0.0),
    "anneal_lr=0": dict(anneal_lr=0.0),
    "ortho_init=0": dict(ortho_init=0.0),
    "tanh=0": dict(tanh=0.0),
    "clip_surrogate=0": dict(clip_surrogate=0.0),
    "kle_stop": dict(kl_mode=1.0, kl_target=TINY_TARGET),
    "kle_rollback": dict(kl_mode=2.0, kl_target=TINY_TARGET),
    "adaptive_beta": dict(kl_adaptive=1.0, kl_coef=1.0, clip_surrogate=0.0),
}
LANE = {name: i for i, name in enumerate(SWEEP)}
SWITCH_FLIPS = ["norm_adv=0", "norm_obs=1", "scale_reward=1", "clip_value=1", "clip_grad=0",
                "anneal_lr=0", "ortho_init=0", "tanh=0", "clip_surrogate=0"]

# vmap batches matmuls and reductions differently from a single run, so a lane agrees with
# its run done alone only up to float32 rounding: the tolerance of tests/test_train.py's
# sweep test. Measured for lanes 0 and 2 of this 14-lane sweep on a 2-core CPU: at most
# 1.2e-7 in a parameter and 4.8e-7 in a metric, ≤ 0.11 of what rtol = atol = 1e-6 allows.
SWEEP_RTOL, SWEEP_ATOL = 1e-6, 1e-6


def _hp(**changes) -> HParams:
    return HParams.make(**(BASE | changes))


def _trees_equal(a, b) -> bool:
    return all(jax.tree.leaves(jax.tree.map(lambda x, y: bool(np.array_equal(x, y)), a, b)))


def _lane(tree, i):
    return jax.tree.map(lambda x: np.asarray(x)[i], tree)


@pytest.fixture(scope="module")
def fam_trainer():
    return make_trainer(FAM)


@pytest.fixture(scope="module")
def fam_train(fam_trainer):
    """jit(train) of FAM, one run: (key, hparams) -> (TrainState, metrics [4])."""
    return jax.jit(fam_trainer.train)


@pytest.fixture(scope="module")
def sweep(fam_trainer):
    """Every SWEEP lane from key 0 as one vmapped program: (states, metrics [lanes, 4])."""
    hps = stack([_hp(**changes) for changes in SWEEP.values()])
    states, metrics = jax.jit(jax.vmap(fam_trainer.train, in_axes=(None, 0)))(jax.random.key(0), hps)
    return states, {k: np.asarray(v) for k, v in metrics.items()}


# ---------------------------------------------------------------------------------------
# 1. Adaptive β

def test_adapt_beta_hand_values():
    # target 3: the band is [3/1.5, 1.5·3] = [2, 4.5], both ends exact in float32.
    beta, target = jnp.float32(0.8), jnp.float32(3.0)
    below, above = np.nextafter(np.float32(2.0), np.float32(0)), np.nextafter(np.float32(4.5), np.float32(9))
    for kl, expected in [(0.0, 0.4), (1.0, 0.4), (below, 0.4),  # KL < target/1.5: halve
                         (2.0, 0.8), (3.0, 0.8), (4.5, 0.8),    # inside, ends included: unchanged
                         (above, 1.6), (100.0, 1.6)]:           # KL > 1.5·target: double
        assert float(adapt_beta(beta, jnp.float32(kl), target)) == np.float32(expected), kl
    # elementwise on arrays, as a vmapped sweep calls it
    np.testing.assert_array_equal(adapt_beta(jnp.float32([1, 1, 1]), jnp.float32([1, 3, 5]), target),
                                  np.float32([0.5, 1, 2]))


def test_beta_follows_the_rule_from_the_logged_kl(sweep):
    _, metrics = sweep
    beta, kl = metrics["beta"][LANE["adaptive_beta"]], metrics["batch_kl"][LANE["adaptive_beta"]]
    assert beta[0] == 1.0  # kl_coef: the β the first iteration trains with
    # metrics["beta"] is the β an iteration trained with; the next one gets the rule applied
    # to this iteration's batch KL (target: the default kl_adaptive_target 0.01)
    target = np.float32(HParams.make().kl_adaptive_target)
    for i in range(len(beta) - 1):
        rule = beta[i] / 2 if kl[i] < target / np.float32(1.5) else (
            beta[i] * 2 if kl[i] > target * np.float32(1.5) else beta[i])
        assert beta[i + 1] == rule, (i, beta, kl)
    assert len(set(beta.tolist())) > 1, f"β never changed: {beta}, KL {kl}"
    # without kl_adaptive the β stays the initial kl_coef (0 here) throughout
    np.testing.assert_array_equal(metrics["beta"][LANE["base"]], 0.0)


# ---------------------------------------------------------------------------------------
# 2-3. KL early stopping at the level of `inner.inner_update`

def _one_batch(trainer, hp, key):
    """TrainState from `key` and the Batch of its first rollout (norm_obs = scale_reward = 0)."""
    cfg, env, nets = trainer.config, trainer.env, trainer.networks
    k_init, k_roll = jax.random.split(key)
    state = trainer.init(k_init, hp)
    _, traj = rollout(env, lambda obs: nets.policy(state.params, obs, hp), state.env_state,
                      state.returns, k_roll, cfg.num_steps, hp.gamma)
    values = nets.value(state.params, traj.obs, hp)
    adv, targets = advantages.gae(traj.reward, values, nets.value(state.params, traj.final_obs, hp),
                                  traj.termination, traj.truncation, hp.gamma, hp.gae_lambda)
    flat = lambda x: x.reshape((cfg.batch_size,) + x.shape[2:])
    batch = Batch(obs=flat(traj.obs), action=flat(traj.action), log_prob=flat(traj.log_prob),
                  dist=jax.tree.map(flat, traj.dist), value=flat(values), advantage=flat(adv),
                  target=flat(targets))
    return state, batch


@pytest.fixture(scope="module")
def fam_batch(fam_trainer):
    return jax.jit(lambda key: _one_batch(fam_trainer, _hp(), key))(jax.random.key(3))


INNER = {
    "K=1": dict(epochs=1.0),
    "none": {},
    "stop": dict(kl_mode=1.0, kl_target=TINY_TARGET),
    "rollback": dict(kl_mode=2.0, kl_target=TINY_TARGET),
    "stop, never": dict(kl_mode=1.0, kl_target=1e9),
    "rollback, never": dict(kl_mode=2.0, kl_target=1e9),
    "none, no clip": dict(clip_grad=0.0),
    "stop, no clip": dict(kl_mode=1.0, kl_target=TINY_TARGET, clip_grad=0.0),
    "rollback, no clip": dict(kl_mode=2.0, kl_target=TINY_TARGET, clip_grad=0.0),
}


@pytest.fixture(scope="module")
def inner_cases(fam_trainer, fam_batch):
    """{case: (params, opt_state, metrics)} after one inner update of FAM's first batch, all
    cases one vmapped program (Config.num_epochs = 3), from the same params and Adam state."""
    state, batch = fam_batch
    loss_fn = inner.make_loss_fn(fam_trainer.networks, FAM.kl_estimator)

    def update(hp):
        return inner.inner_update(loss_fn, inner.optimizers(hp, 0.0), state.params, state.opt_state,
                                  batch, jax.random.key(5), hp, jnp.float32(0.0),
                                  FAM.num_epochs, FAM.num_minibatches)

    out = jax.jit(jax.vmap(update))(stack([_hp(**c) for c in INNER.values()]))
    return state, {name: _lane(out, i) for i, name in enumerate(INNER)}


def test_kle_stop_keeps_the_first_epochs_policy_and_trains_the_critic(inner_cases, assert_trees_equal):
    start, cases = inner_cases
    params, opt, metrics = cases["stop"]
    ref_params, ref_opt, ref_metrics = cases["K=1"]
    assert metrics["kl_last"] > TINY_TARGET  # the first epoch crossed the target ...
    assert metrics["epochs_applied"] == 1.0  # ... so only that one was applied to the policy
    assert ref_metrics["epochs_applied"] == 1.0
    # the policy and its Adam state are those of one epoch, bit for bit (same epoch-0 key)
    assert_trees_equal(params["actor"], ref_params["actor"])
    assert_trees_equal(opt["policy"], ref_opt["policy"])
    assert not _trees_equal(params["actor"], start.params["actor"])
    # the critic kept training for the other two epochs
    assert not _trees_equal(params["critic"], ref_params["critic"])
    assert int(opt["value"][0].count) == 3 * FAM.num_minibatches
    assert int(opt["policy"][0].count) == FAM.num_minibatches


def test_kle_rollback_restores_the_policy_and_trains_the_critic(inner_cases, assert_trees_equal):
    start, cases = inner_cases
    params, opt, metrics = cases["rollback"]
    assert metrics["kl_last"] > TINY_TARGET
    assert metrics["epochs_applied"] == 0.0
    assert_trees_equal(params["actor"], start.params["actor"])
    assert_trees_equal(opt["policy"], start.opt_state["policy"])
    assert not _trees_equal(params["critic"], start.params["critic"])
    assert int(opt["value"][0].count) == 3 * FAM.num_minibatches
    # After the first epoch both modes update the critic alone, and the first epoch is the
    # same computation in both (the rollback comes after it), so their critics agree exactly.
    assert_trees_equal(params["critic"], cases["stop"][0]["critic"])
    assert_trees_equal(opt["value"], cases["stop"][1]["value"])


def test_without_grad_clipping_the_critic_ignores_early_stopping(inner_cases, assert_trees_equal):
    # The value network has its own parameters, optimizer and loss term, so only the shared
    # global-norm clip couples it to the policy. Without the clip, the K epochs of the critic
    # are the same whatever the policy does; with it (grad norms here are > 0.5) they are not.
    _, cases = inner_cases
    none = cases["none, no clip"][0]["critic"]
    assert_trees_equal(cases["stop, no clip"][0]["critic"], none)
    assert_trees_equal(cases["rollback, no clip"][0]["critic"], none)
    assert cases["none"][2]["grad_norm"] > HParams.make().max_grad_norm
    assert not _trees_equal(cases["stop"][0]["critic"], cases["none"][0]["critic"])


@pytest.mark.parametrize("mode", ["stop", "rollback"])
def test_a_target_never_crossed_is_no_early_stopping(inner_cases, mode, assert_trees_equal):
    _, cases = inner_cases
    assert_trees_equal(cases[f"{mode}, never"], cases["none"])
    assert cases["none"][2]["epochs_applied"] == 3.0


def test_early_stopping_in_training(sweep):
    _, metrics = sweep
    applied = metrics["epochs_applied"]
    np.testing.assert_array_equal(applied[LANE["kle_stop"]], 1.0)
    np.testing.assert_array_equal(applied[LANE["kle_rollback"]], 0.0)
    np.testing.assert_array_equal(applied[LANE["base"]], 3.0)
    assert np.all(metrics["kl_last"][LANE["kle_stop"]] > TINY_TARGET)


def test_kl_estimator_choice_changes_kl_last(fam_trainer, fam_batch):
    # One epoch of one minibatch: the early-stopping KL is then measured on the whole batch
    # (shuffled), so each estimator's kl_last is that estimator applied to θ* by hand.
    state, batch = fam_batch
    nets, hp = fam_trainer.networks, _hp(epochs=1.0)

    @jax.jit
    def kl_lasts(params, opt_state, batch):
        out = {}
        for est in KL_ESTIMATORS:
            loss_fn = inner.make_loss_fn(nets, est)
            theta, _, m = inner.inner_update(loss_fn, inner.optimizers(hp, 0.0), params, opt_state,
                                             batch, jax.random.key(5), hp, 0.0, 1, 1)
            dist = nets.policy(theta, batch.obs, hp)
            log_ratio = log_prob(dist, batch.action, nets.discrete) - batch.log_prob
            out[est] = m["kl_last"], losses.mean_kl(est, batch.dist, dist, log_ratio, nets.discrete)
        return out

    out = {k: np.asarray(v) for k, v in kl_lasts(state.params, state.opt_state, batch).items()}
    for est, (kl_last, by_hand) in out.items():
        # the same mean over a permuted batch: float32 summation order only (measured 2.8e-7)
        np.testing.assert_allclose(kl_last, by_hand, rtol=2e-6, err_msg=est)
    values = [float(out[est][0]) for est in KL_ESTIMATORS]
    assert len(set(values)) == 3, dict(zip(KL_ESTIMATORS, values))
    assert out["analytic"][0] > 0 and out["k3"][0] > 0


# ---------------------------------------------------------------------------------------
# 4. A masked epoch budget equals the same budget compiled statically

def test_masked_budget_equals_static_budget(fam_train, assert_trees_equal):
    # Epoch e shuffles with jax.random.split(key, Config.num_epochs)[e]; JAX's default
    # partitionable threefry makes split(key, 3) the first 3 rows of split(key, 6), so the
    # masked program sees the same shuffles as the static one.
    masked = jax.jit(make_trainer(FAM.replace(num_epochs=6)).train)
    hp, key = _hp(epochs=3.0), jax.random.key(11)
    state3, metrics3 = fam_train(key, hp)
    state6, metrics6 = masked(key, hp)
    assert_trees_equal(state6, state3)
    for name in metrics3:
        np.testing.assert_array_equal(metrics6[name], metrics3[name], err_msg=name)
    np.testing.assert_array_equal(metrics6["epochs_applied"], 3.0)
    # and the mask is what limits it: all 6 epochs give another run
    state66, _ = masked(key, hp.replace(epochs=jnp.float32(6.0)))
    assert not _trees_equal(state66.params, state3.params)


# ---------------------------------------------------------------------------------------
# 5. Each switch changes a run, and its off state is the documented formula

@pytest.mark.parametrize("flip", SWITCH_FLIPS)
def test_switch_changes_the_run(sweep, flip):
    states, metrics = sweep
    base, other = LANE["base"], LANE[flip]
    assert not np.allclose(metrics["policy_loss"][base], metrics["policy_loss"][other], rtol=1e-4, atol=0)
    differs = [not np.allclose(a[base], a[other], rtol=1e-4, atol=0)
               for a in jax.tree.leaves(states.params)]
    assert any(differs)


def test_the_clips_bite_in_the_base_run(sweep):
    # otherwise turning clip_surrogate, clip_value or clip_grad off could change nothing
    _, metrics = sweep
    assert np.any(metrics["clip_frac"][LANE["base"]] > 0)
    assert np.all(metrics["grad_norm"][LANE["base"]] > HParams.make().max_grad_norm)


def test_off_states_are_the_plain_formulas():
    rng = np.random.default_rng(0)
    x = jnp.asarray(rng.normal(3.0, 2.0, (50, 4)), jnp.float32)
    stats = normalize.RunningStats(jnp.float32(10.0), jnp.float32([1, -2, 0.5, 4]), jnp.float32([4, 0.25, 1, 9]))
    # losses.normalize, normalize.normalize, normalize.scale_rewards: off is the identity
    return_stats = normalize.RunningStats(jnp.float32(10.0), jnp.float32(1.0), jnp.float32(9.0))
    for switch in (lambda on: losses.normalize(x, on), lambda on: normalize.normalize(stats, x, on),
                   lambda on: normalize.scale_rewards(return_stats, x, on)):
        np.testing.assert_array_equal(switch(0.0), x)
        assert not np.allclose(switch(1.0), x)
    # on states against NumPy: (x − mean)/√(var + 1e-8) clipped to ±10; r/√(var + 1e-8)
    xs = np.asarray(x, np.float64)
    np.testing.assert_allclose(normalize.normalize(stats, x, 1.0),
                               np.clip((xs - np.asarray(stats.mean)) / np.sqrt(np.asarray(stats.var) + 1e-8), -10, 10),
                               rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(normalize.scale_rewards(return_stats, x, 1.0), np.clip(xs / np.sqrt(9 + 1e-8), -10, 10),
                               rtol=1e-6)
    # value loss, clip off: ½E[(V − t)²], with V far enough from V_old for the clip to matter
    v, v_old, t = (jnp.asarray(rng.normal(0, 1, 64), jnp.float32) for _ in range(3))
    np.testing.assert_allclose(losses.value_loss(v, v_old, t, 0.05, 0.0),
                               0.5 * np.mean((np.asarray(v, np.float64) - np.asarray(t)) ** 2), rtol=1e-6)
    assert losses.value_loss(v, v_old, t, 0.05, 1.0) > losses.value_loss(v, v_old, t, 0.05, 0.0)
    # surrogate, clip off: −E[r·A], ratios well outside [0.8, 1.2]
    r, a = jnp.asarray(rng.uniform(0.2, 3.0, 64), jnp.float32), jnp.asarray(rng.normal(0, 1, 64), jnp.float32)
    np.testing.assert_allclose(losses.surrogate(r, a, 0.2, 0.0),
                               -np.mean(np.asarray(r, np.float64) * np.asarray(a)), rtol=1e-6)
    assert not np.isclose(losses.surrogate(r, a, 0.2, 1.0), losses.surrogate(r, a, 0.2, 0.0))


@pytest.mark.parametrize("clip_grad", [0.0, 1.0])
def test_clip_grad_switch_on_a_huge_gradient(clip_grad):
    # L = a·w + b·v has the gradient (a, b) = ([3e6, 0], [4e6]) everywhere, global norm 5e6.
    # With SGD at step 1, one minibatch step moves the params by minus the (clipped) gradient:
    # clip off, by (a, b) itself; clip on (max norm 0.5), by (a, b)·0.5/5e6 = ([0.3, 0], [0.4]).
    a, b = jnp.float32([3e6, 0.0]), jnp.float32([4e6])

    def loss_fn(params, batch, hp, beta):
        return a @ params["actor"]["w"] + b @ params["critic"]["v"], {"kl": jnp.float32(0.0)}

    params = {"actor": {"w": jnp.zeros(2, jnp.float32)}, "critic": {"v": jnp.zeros(1, jnp.float32)}}
    txs = {"policy": optax.sgd(1.0), "value": optax.sgd(1.0)}
    opt_state = {"policy": txs["policy"].init({"actor": params["actor"]}),
                 "value": txs["value"].init({"critic": params["critic"]})}
    zeros = jnp.zeros((4, 1), jnp.float32)
    batch = Batch(obs=zeros, action=zeros, log_prob=zeros[:, 0], dist=zeros, value=zeros[:, 0],
                  advantage=zeros[:, 0], target=zeros[:, 0])
    hp = HParams.make(epochs=1.0, clip_grad=clip_grad, max_grad_norm=0.5)
    theta, _, metrics = inner.inner_update(loss_fn, txs, params, opt_state, batch, jax.random.key(0),
                                           hp, 0.0, 1, 1)
    scale = 0.5 / 5e6 if clip_grad else 1.0
    np.testing.assert_allclose(theta["actor"]["w"], [-3e6 * scale, 0.0], rtol=1e-6)
    np.testing.assert_allclose(theta["critic"]["v"], [-4e6 * scale], rtol=1e-6)
    np.testing.assert_allclose(metrics["grad_norm"], 5e6, rtol=1e-6)  # measured before the clip


@pytest.mark.parametrize("anneal", [0.0, 1.0])
def test_anneal_lr_switch(anneal):
    # First Adam step: m̂ = g and v̂ = g², so the update is −lr·(1 − anneal·progress)·g/(|g| + 1e-5).
    # optax divides by the bias correction 1 − 0.999 computed in float32, 1.3e-5 off the
    # (1 − β2) that scaled v, so v̂ is 1.3e-5 relative off g² and the step 6.6e-6 (measured):
    # rtol 2e-5. The exact claim, that with anneal_lr=0 the step is lr times Adam's direction,
    # is the bitwise comparison with optax's own scale_by_adam.
    hp = HParams.make(lr=0.1, lr_critic=0.25, anneal_lr=anneal)
    txs = inner.optimizers(hp, 0.7)
    g = jnp.float32([1.0, -2.0, 0.5, 1e-3])
    adam, _ = optax.scale_by_adam(eps=1e-5).update(g, optax.scale_by_adam(eps=1e-5).init(g))
    for group, lr in (("policy", 0.1), ("value", 0.25)):
        update, _ = txs[group].update(g, txs[group].init(g))
        expected = -lr * (1 - anneal * 0.7) * np.asarray(g, np.float64) / (np.abs(np.asarray(g, np.float64)) + 1e-5)
        np.testing.assert_allclose(update, expected, rtol=2e-5, err_msg=group)
        if not anneal:  # the step is the learning rate itself, bit for bit
            np.testing.assert_array_equal(update, -jnp.float32(lr) * adam)


def test_adam_eps_is_adams_epsilon():
    # First step −lr·g/(|g| + ε): at |g| = 1e-6, ε = 1e-5 gives a step of 0.09·lr and Brax's 1e-8
    # one of 0.99·lr
    g = jnp.float32([1e-6, -1.0])
    for eps in (1e-5, 1e-8):
        tx = inner.optimizers(HParams.make(lr=1.0, anneal_lr=0.0, adam_eps=eps), 0.0)["policy"]
        update, _ = tx.update(g, tx.init(g))
        np.testing.assert_allclose(update, -np.float64(g) / (np.abs(np.float64(g)) + eps), rtol=1e-4)


def _np_mlp(p, x, act):
    layers = sorted(p["params"], key=lambda name: int(name.split("_")[1]))
    for i, name in enumerate(layers):
        x = x @ np.asarray(p["params"][name]["kernel"], np.float64) + np.asarray(p["params"][name]["bias"])
        if i < len(layers) - 1:
            x = act(x)
    return x


@pytest.mark.parametrize("discrete", [True, False])
def test_activation_switch_against_numpy(discrete):
    nets = Networks((16, 8), 2, discrete, shared=False)
    obs = jnp.asarray(np.random.default_rng(1).normal(0, 2, (32, 4)), jnp.float32)
    acts = {1.0: np.tanh, 0.0: lambda z: np.maximum(z, 0.0)}

    @jax.jit
    def forward(hp):
        params = nets.init(jax.random.key(2), obs[0], hp)
        return params, nets.policy(params, obs, hp), nets.value(params, obs, hp)

    outs = {}
    for tanh, act in acts.items():
        params, dist, value = forward(HParams.make(tanh=tanh))
        mean = dist if discrete else dist[0]
        # float32 vs float64 forward: measured 1.9e-9 on logits ≤ 0.023 (head gain 0.01) and
        # 2.1e-7 on values ≤ 1.4
        np.testing.assert_allclose(mean, _np_mlp(params["actor"], np.asarray(obs, np.float64), act),
                                   rtol=1e-5, atol=2e-8)
        np.testing.assert_allclose(value,
                                   _np_mlp(params["critic"], np.asarray(obs, np.float64), act)[:, 0],
                                   rtol=1e-5, atol=2e-6)
        if not discrete:
            np.testing.assert_array_equal(dist[1], np.zeros((32, 2)))
        outs[tanh] = np.asarray(mean)
    assert not np.allclose(outs[0.0], outs[1.0])


def test_critic_widths_apart_from_the_policy():
    # Brax's layout: a narrow deep policy and a wide value network; the forward pass is the
    # same NumPy MLP over each network's own layers.
    nets = Networks((4, 4, 4), 2, False, shared=False, critic_hidden_sizes=(16, 16))
    obs = jnp.asarray(np.random.default_rng(3).normal(0, 1, (8, 5)), jnp.float32)
    hp = HParams.make()
    params = nets.init(jax.random.key(0), obs[0], hp)
    shapes = lambda part: [params[part]["params"][f"Dense_{i}"]["kernel"].shape
                           for i in range(len(params[part]["params"]))]
    assert shapes("actor") == [(5, 4), (4, 4), (4, 4), (4, 2)]
    assert shapes("critic") == [(5, 16), (16, 16), (16, 1)]
    np.testing.assert_allclose(nets.value(params, obs, hp),
                               _np_mlp(params["critic"], np.asarray(obs, np.float64), np.tanh)[:, 0],
                               rtol=1e-5, atol=2e-6)


def test_ortho_init_switch():
    nets = Networks((16, 8), 2, True, shared=False)
    obs = jnp.zeros((4,), jnp.float32)
    init = jax.jit(lambda hp: nets.init(jax.random.key(4), obs, hp))
    ortho, lecun = init(HParams.make(ortho_init=1.0)), init(HParams.make(ortho_init=0.0))
    # gains: √2 for hidden layers, 0.01 for the policy head, 1 for the value head
    gains = {"actor": [np.sqrt(2), np.sqrt(2), 0.01], "critic": [np.sqrt(2), np.sqrt(2), 1.0]}
    for part, part_gains in gains.items():
        for i, gain in enumerate(part_gains):
            w = np.asarray(ortho[part]["params"][f"Dense_{i}"]["kernel"], np.float64)
            # orthonormal columns (tall or square kernel) or rows (wide), scaled by the gain;
            # float32 QR: measured 3.5e-7·gain² off
            gram = w.T @ w if w.shape[0] >= w.shape[1] else w @ w.T
            np.testing.assert_allclose(gram, gain**2 * np.eye(len(gram)), atol=3e-6 * gain**2,
                                       err_msg=f"{part} Dense_{i}")
            w0 = np.asarray(lecun[part]["params"][f"Dense_{i}"]["kernel"], np.float64)
            assert not np.allclose(w0, w)
            if min(w0.shape) > 1:  # a Gaussian kernel's Gram is far from ∝ I (measured ≥ 0.32)
                g0 = w0.T @ w0 if w0.shape[0] >= w0.shape[1] else w0 @ w0.T
                d = np.sqrt(np.diag(g0))
                assert np.max(np.abs(g0 / np.outer(d, d) - np.eye(len(g0)))) > 0.1, f"{part} Dense_{i}"
    for tree in (ortho, lecun):
        for path, leaf in jax.tree_util.tree_leaves_with_path(tree):
            if "bias" in jax.tree_util.keystr(path):
                np.testing.assert_array_equal(leaf, 0.0)


def test_vmapped_init_equals_each_run_alone_with_unbatched_qr():
    """vmap over runs gives each run's own init, and lowers every LAPACK call with batch 1:
    a batched QR is what deadlocked XLA's CPU pool under jaxlib 0.10 (see networks.orthogonal)."""
    nets = Networks((16, 8), 2, False, shared=False)
    obs = jnp.zeros((3,), jnp.float32)
    keys = jax.random.split(jax.random.key(7), 3)
    hps = stack([HParams.make(ortho_init=v) for v in (1.0, 0.0, 1.0)])
    init = jax.vmap(lambda k, hp: nets.init(k, obs, hp))
    batched = jax.jit(init)(keys, hps)
    init_one = jax.jit(lambda k, hp: nets.init(k, obs, hp))
    for i in range(3):
        alone = init_one(keys[i], jax.tree.map(lambda x: x[i], hps))
        jax.tree.map(lambda b, a: np.testing.assert_array_equal(b[i], a), batched, alone)
    text = jax.jit(init).lower(keys, hps).as_text()
    lapack = re.findall(r"custom_call @(lapack_\w+).*?num_batch_dims = \"(\d+)\"", text)
    assert {name for name, _ in lapack} >= {"lapack_sgeqrf_ffi", "lapack_sorgqr_ffi"} or \
        jax.default_backend() != "cpu", lapack
    assert all(n == "0" for _, n in lapack), lapack


# ---------------------------------------------------------------------------------------
# 6. The normalizer's statistics against NumPy

def _np_stats_with_prior(x, prior=1e-4):
    """Mean and variance of x [n, ...] together with the prior RunningStats.zeros starts from:
    a pseudo-sample of weight 1e-4 with mean 0 and variance 1 (float64)."""
    n = x.shape[0]
    mean = x.sum(axis=0) / (prior + n)
    m2 = prior * (1.0 + mean**2) + ((x - mean) ** 2).sum(axis=0)
    return mean, m2 / (prior + n)


def test_running_stats_match_numpy_on_a_stream():
    rng = np.random.default_rng(0)
    sizes = [1, 5, 32, 100, 7, 64, 2]
    chunks = [rng.normal([5.0, -2.0, 0.1], [2.0, 0.5, 3.0], (n, 3)).astype(np.float32) for n in sizes]
    stats = normalize.RunningStats.zeros((3,))
    for chunk in chunks:
        stats = normalize.update(stats, jnp.asarray(chunk))
    x = np.concatenate(chunks).astype(np.float64)
    np.testing.assert_allclose(stats.count, 1e-4 + x.shape[0], rtol=1e-7)
    mean, var = _np_stats_with_prior(x)
    # float32 rounding of 7 Chan merges of data of scale ≤ 5, each at ~6e-8 of that scale:
    # measured at most 2.5e-7 absolute in the mean (5e-8 of its 4.85; the third mean, 0.005,
    # is off by 2.8e-8, a cancellation, hence the atol) and 1.7e-7 relative in the variance
    np.testing.assert_allclose(stats.mean, mean, rtol=1e-6, atol=2e-7)
    np.testing.assert_allclose(stats.var, var, rtol=1e-6)
    # against np.mean/np.var alone the prior (n = 211) shifts the mean by 1e-4·x̄/n ≈ 2.3e-6
    # and the variance by about 1e-4·(1 − var + x̄²)/n ≈ 9.7e-6 (first coordinate; measured
    # 2.1e-6 and 1.04e-5)
    np.testing.assert_allclose(stats.mean, x.mean(axis=0), atol=5e-6, rtol=0)
    np.testing.assert_allclose(stats.var, x.var(axis=0), atol=3e-5, rtol=0)
    assert not np.allclose(stats.var, x[-50:].var(axis=0), atol=3e-5, rtol=0)  # the whole stream counts


def test_training_obs_stats_are_numpys_over_all_rollouts(tiny_trainer, tiny_run):
    trainer, hp = tiny_trainer, HParams.make(norm_obs=1.0, epochs=2.0)
    cfg = trainer.config

    @jax.jit
    def raw_observations(state):
        # the rollout Trainer.step makes: its key split, the policy on normalized obs
        _, k_roll, _ = jax.random.split(state.key, 3)
        (env_state, _), traj = rollout(trainer.env, lambda obs: trainer.policy(state, obs, hp),
                                       state.env_state, state.returns, k_roll, cfg.num_steps, hp.gamma)
        return traj.obs.reshape(-1, trainer.env.observation_size), env_state.obs

    state = trainer.init(jax.random.key(0), hp)
    seen = []
    for _ in range(cfg.num_iterations):
        obs, last = raw_observations(state)
        state, _ = tiny_run(state, hp, 1)
        # the regenerated rollout is the one training made: it ends where training's did
        np.testing.assert_array_equal(last, state.env_state.obs)
        seen.append(np.asarray(obs, np.float64))
    x = np.concatenate(seen)
    assert x.shape[0] == cfg.num_iterations * cfg.batch_size
    mean, var = _np_stats_with_prior(x)
    # float32 rounding of 4 merges of obs of scale ≤ 1 (means ~0.001-0.02, variances
    # 0.0016-0.43): measured at most 1.6e-9 absolute in a mean and 2.8e-8 relative in a variance
    np.testing.assert_allclose(state.obs_stats.mean, mean, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(state.obs_stats.var, var, rtol=1e-6)
    # the count is 128.0001 rounded to float32 (half an ulp at 128 is 6e-8 relative)
    np.testing.assert_allclose(state.obs_stats.count, 1e-4 + x.shape[0], rtol=2e-7)


# ---------------------------------------------------------------------------------------
# 7. A diverging run inside a sweep

def test_divergent_run_is_isolated_and_marked(sweep, fam_train, tmp_path):
    states, all_metrics = sweep
    metrics = {k: v[:3] for k, v in all_metrics.items()}  # lanes base, diverging, norm_obs=1
    names = list(SWEEP)[:3]
    assert not np.all(np.isfinite(metrics["policy_loss"][1]))
    assert all(np.all(np.isfinite(metrics[name][[0, 2]])) for name in stats.LOSS_METRICS)
    for i in (0, 2):
        alone_state, alone = fam_train(jax.random.key(0), _hp(**SWEEP[names[i]]))
        jax.tree.map(lambda a, b: np.testing.assert_allclose(a, b, rtol=SWEEP_RTOL, atol=SWEEP_ATOL),
                     _lane(states.params, i), alone_state.params)
        for name in alone:
            np.testing.assert_allclose(metrics[name][i], alone[name], rtol=SWEEP_RTOL, atol=SWEEP_ATOL,
                                       err_msg=f"{names[i]}: {name}")
    diverged, first = report.divergence(metrics)
    np.testing.assert_array_equal(diverged, [False, True, False])

    runs = [{"run": i, "seed": 0, "variant": name, "env": FAM.env, "lr": float(_hp(**SWEEP[name]).lr)}
            for i, name in enumerate(names)]
    folder = report.write_run_folder(tmp_path / "run", dataclasses.asdict(FAM), runs, metrics, ["lr"])
    rows = report.load_run_folder(folder)["rows"]
    np.testing.assert_array_equal(rows["diverged"], (rows["run"] == 1).astype(int))
    assert np.sum(rows["run"] == 1) == FAM.num_iterations
    summary = (folder / "summary.md").read_text()
    assert "diverged: 1" in summary
    listed = summary.split("## Diverged runs")[1].split("\n\n")[1]
    table = [line for line in listed.splitlines()[2:] if line.startswith("|")]
    assert len(table) == 1, listed
    # run, seed, variant, lr, first non-finite iteration, its env_steps, non-finite metrics
    cells = [c.strip() for c in table[0].strip("|").split("|")]
    bad = np.zeros(FAM.num_iterations, bool)
    for name in stats.LOSS_METRICS:
        bad |= ~np.isfinite(metrics[name][1])
    first_bad = int(np.flatnonzero(bad)[0])
    assert int(first[1]) == first_bad
    assert cells[:3] == ["1", "0", "diverging"] and float(cells[3]) == 1e4, cells
    assert cells[4:6] == [str(first_bad), str((first_bad + 1) * FAM.batch_size)], cells


# ---------------------------------------------------------------------------------------
# 8. The shared torso

def test_shared_network_trains():
    trainer = make_trainer(FAM.replace(shared_network=True))
    hp = _hp()
    start = trainer.init(jax.random.key(0), hp)
    state, metrics = jax.jit(trainer.train)(jax.random.key(0), hp)
    assert set(state.params) == {"shared", "actor", "critic"}
    assert set(state.opt_state["policy"][0].mu) == {"shared", "actor"}  # the torso trains as policy
    assert set(state.params["actor"]["params"]) == {"Dense_0"}  # linear heads on the torso
    assert set(state.params["critic"]["params"]) == {"Dense_0"}
    for name, value in metrics.items():
        if name not in ("episode_return", "episode_length"):  # NaN where no episode ended
            assert np.all(np.isfinite(value)), name
    for part in state.params:
        assert not _trees_equal(state.params[part], start.params[part]), part
