"""The deterministic evaluation compiled into the training program (Config.eval_every)."""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from experiments import sweep
from ppo_jax import Config, HParams, make_trainer
from ppo_jax.evaluation import eval_key

TINY = Config(env="cartpole", num_envs=4, num_steps=8, num_minibatches=2, num_epochs=2,
              total_env_steps=4 * 8 * 4, hidden_sizes=(16, 16), max_episode_steps=12)


def _loop_episode(trainer, state, hp, key, cap):
    """One greedy episode by hand: a Python loop of single-env steps, (return, length)."""
    task = trainer.env.env
    policy = jax.jit(lambda obs: trainer.policy(state, obs, hp))
    step = jax.jit(task.step)
    s, total, length = task.reset(key), 0.0, 0
    for _ in range(cap):
        dist = policy(s.obs)
        action = jnp.argmax(dist) if task.discrete else jnp.clip(dist[0], task.action_low, task.action_high)
        s = step(s, action)
        total += float(s.reward)
        length += 1
        if float(s.termination) > 0:
            break
    return total, length


@pytest.mark.parametrize("env, cap", [("cartpole", 40), ("pendulum", 25)])
def test_in_program_evaluation_equals_a_step_by_step_loop(env, cap):
    cfg = TINY.replace(env=env, max_episode_steps=None, eval_every=2, eval_envs=3, eval_steps=cap)
    trainer = make_trainer(cfg)
    hp = HParams.make(norm_obs=1.0)  # the normalizer the evaluation must use too
    step = jax.jit(trainer.step)
    s1, m1 = step(trainer.init(jax.random.key(3), hp), hp)
    s2, m2 = step(s1, hp)
    assert np.isnan(m1["eval_return"]) and np.isnan(m1["eval_length"])  # not due at iteration 1
    episodes = [_loop_episode(trainer, s2, hp, k, cap) for k in jax.random.split(eval_key(s2.key), 3)]
    returns, lengths = np.array(episodes).T
    np.testing.assert_allclose(float(m2["eval_return"]), returns.mean(), rtol=1e-5)
    np.testing.assert_allclose(float(m2["eval_length"]), lengths.mean(), rtol=1e-6)
    if env == "cartpole":  # an untrained CartPole policy falls before the cap: the mask is exercised
        assert lengths.min() < cap
    else:
        assert np.all(lengths == cap)


def test_evaluate_apart_from_the_program_plays_what_the_program_does():
    """`Trainer.evaluate` on the state an iteration returned, with only its params, obs_stats and
    key kept, gives that iteration's in-program eval_return and eval_length."""
    cfg = TINY.replace(env="pendulum", max_episode_steps=None, eval_every=2, eval_envs=3, eval_steps=25)
    trainer = make_trainer(cfg)
    hp = HParams.make(norm_obs=1.0)
    state, m = jax.jit(trainer.run, static_argnums=2)(trainer.init(jax.random.key(4), hp), hp, 4)
    snapshot = state.replace(env_state=None, opt_state=None, outer_state=None, returns=None)
    apart = jax.jit(trainer.evaluate)(snapshot, hp)
    for name in ("eval_return", "eval_length"):
        np.testing.assert_allclose(float(apart[name]), float(m[name][-1]), rtol=1e-6, err_msg=name)
    other = jax.jit(trainer.evaluate)(snapshot.replace(key=jax.random.key(9)), hp)  # other starts
    assert float(other["eval_return"]) != float(apart["eval_return"])


def test_training_is_bitwise_the_same_with_evaluation_on_and_off(tiny_trainer, tiny_train, assert_trees_equal):
    """Two runs (other seeds, other learning rates) of the session's TINY program, off, and of
    the same config evaluating every 2 iterations."""
    assert tiny_trainer.config == TINY
    on_train = jax.jit(make_trainer(TINY.replace(eval_every=2, eval_envs=5)).train)
    for seed, hp in enumerate([HParams.make(), HParams.make(lr=1e-3)]):
        key = jax.random.key(seed)
        (off_state, off_m), (on_state, on_m) = tiny_train(key, hp), on_train(key, hp)
        assert set(on_m) - set(off_m) == {"eval_return", "eval_length"}
        assert_trees_equal({k: on_m[k] for k in off_m}, off_m)
        assert_trees_equal(on_state.params, off_state.params)
        assert_trees_equal(on_state.env_state, off_state.env_state)
        evaluated = np.isfinite(np.asarray(on_m["eval_return"]))
        np.testing.assert_array_equal(evaluated, [False, True, False, True])
        lengths = np.asarray(on_m["eval_length"])[evaluated]
        assert np.all((lengths >= 1) & (lengths <= 12))  # within the training's time limit


@pytest.mark.parametrize("change, message", [
    (dict(eval_every=-1), "Config.eval_every must be a whole number >= 0, got -1"),
    (dict(eval_every=2.5), "Config.eval_every must be a whole number >= 0, got 2.5"),
    (dict(eval_every=True), "Config.eval_every must be a whole number >= 0, got True"),
    (dict(eval_every=2, eval_envs=0), "Config.eval_envs must be a whole number >= 1, got 0"),
    (dict(eval_steps=0), "Config.eval_steps must be a whole number >= 1 or None"),
])
def test_bad_evaluation_settings_are_refused(change, message):
    with pytest.raises(ValueError, match=message):
        TINY.replace(**change).validate()


def test_the_cli_takes_eval_every_as_a_config_field_and_refuses_bad_values(capsys, monkeypatch):
    def no_compile(*a, **k):
        raise AssertionError("compiled despite bad input")

    monkeypatch.setattr(jax, "jit", no_compile)
    assert sweep.main(["outer_lr", "--preset", "tiny", "--config", "eval_every=-3"]) == 2
    assert "Config.eval_every must be a whole number >= 0, got -3" in capsys.readouterr().err
    assert sweep.main(["outer_lr", "--preset", "tiny", "--set", "eval_every=5"]) == 2
    assert "['eval_every'] are Config fields (static)" in capsys.readouterr().err
    p = sweep.plan_of(["outer_lr", "--preset", "tiny", "--config", "eval_every=5", "--config", "eval_envs=16"])
    assert {(c.eval_every, c.eval_envs) for c in p.configs.values()} == {(5, 16)}


def test_the_run_folder_shows_the_evaluation(tmp_path):
    from experiments import report

    runs = [{"run": r, "seed": r, "variant": "ppo", "env": "cartpole"} for r in range(2)]
    iters = 6
    metrics = {k: np.ones((2, iters)) for k in report.REQUIRED_METRICS}
    metrics["env_steps"] = np.tile(100.0 * np.arange(1, iters + 1), (2, 1))
    evals = np.full((2, iters), np.nan)
    evals[:, 2::3] = [[5.0, 7.0], [9.0, 11.0]]  # iterations 3 and 6; the last ones are 7 and 11
    metrics |= {"eval_return": evals, "eval_length": evals}
    folder = report.write_run_folder(tmp_path / "run", {}, runs, metrics, [])
    summary = (folder / "summary.md").read_text()
    assert "| n seeds | diverged | final return | policy loss | mean reward | approx KL (k3) | final eval return |" in summary
    assert "| 2 | 0 | 1 [1, 1] | 1 [1, 1] | 1 [1, 1] | 1 [1, 1] | 9 [-16.41, 34.41] |" in summary
    assert (folder / "plot_eval_return.png").stat().st_size > 0
    rows = report.load_run_folder(folder)["rows"]
    np.testing.assert_array_equal(rows["eval_return"], evals.ravel())


@pytest.mark.parametrize("env", ["cartpole", "pendulum"])
@pytest.mark.parametrize("use_random", [False, True])
def test_playing_runs_at_once_equals_each_run_vmapped(env, use_random):
    """`play(runs=r)` (one loop over every run, as experiments.evaluate plays a program) gives each
    run's episodes as vmapping the one-run play over the runs does, from the same starts."""
    from ppo_jax import evaluation, stack

    trainer = make_trainer(TINY.replace(env=env, max_episode_steps=None))
    task = trainer.env.env
    hp = stack([HParams.make(norm_obs=1.0)] * 3)
    states = jax.vmap(trainer.init)(jax.random.split(jax.random.key(5), 3), hp)  # 3 policies apart
    act = lambda s, obs, h: evaluation.greedy_action(trainer.policy(s, obs, h), task.discrete,
                                                     task.action_low, task.action_high)
    key, cap = jax.random.key(1), 30

    def one(s, h):
        return evaluation.play(task, cap, lambda obs: act(s, obs, h), key, 4, use_random)

    each = jax.jit(jax.vmap(one))(states, hp)
    at_once = jax.jit(lambda: evaluation.play(task, cap, lambda obs: jax.vmap(act)(states, obs, hp), key, 4,
                                              use_random, runs=3))()
    for name in ("returns", "lengths", "terminated"):
        np.testing.assert_allclose(getattr(at_once, name), getattr(each, name), rtol=1e-6, err_msg=name)
    assert at_once.returns.shape == (3, 4)
    if not use_random:  # the policies differ, so their episodes do
        assert len({tuple(np.asarray(r)) for r in at_once.returns}) > 1
