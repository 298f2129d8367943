"""A saved program keeps only the env state that training reads again (envs.compact), and a run
resumed from it is bitwise the uninterrupted one, on an MJX task and on a pure-JAX one."""
import jax
import numpy as np
import pytest

from envs import compact
from experiments.runner import restore_program, save_program
from ppo_jax import Config, HParams, make_trainer, stack


def _sizes(state) -> int:
    return sum(np.prod(np.shape(x)) * x.dtype.itemsize for x in jax.tree.leaves(state)
               if not jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key))


def test_an_mjx_state_keeps_the_physics_inputs_and_drops_what_a_step_rewrites():
    kept = compact.kept("hopper")
    on = {p for p, k in kept.items() if k and p.startswith(".inner")}
    for field in ("qpos", "qvel", "qacc_warmstart", "time"):
        assert f".inner.data.{field}" in on
    dropped = {p for p, k in kept.items() if not k}
    assert ".inner.data._impl.efc_J" in dropped and ".inner.data.xpos" in dropped
    assert all(p.startswith(".info['next_start']") or p.startswith(".inner") for p in dropped)
    assert ".obs" in on | {p for p, k in kept.items() if k} and kept[".key"]


@pytest.mark.parametrize("env, steps", [("inverted_pendulum", 8), ("cartpole", 8)])
def test_a_run_resumed_from_the_small_state_is_bitwise_the_uninterrupted_one(tmp_path, env, steps,
                                                                             assert_trees_equal):
    """2 runs × 4 envs, 2 chunks of 2 iterations straight through, or one chunk, save, restore
    and the second: the same metrics and final state, leaf for leaf."""
    cfg = Config(env=env, num_envs=4, num_steps=steps, num_minibatches=2, num_epochs=2,
                 total_env_steps=4 * steps * 4, hidden_sizes=(16,), max_episode_steps=10)
    trainer = make_trainer(cfg)
    hp = stack([HParams.make(norm_obs=1, scale_reward=1), HParams.make(lr=1e-3, norm_obs=1, scale_reward=1)])
    keys = jax.vmap(jax.random.key)(np.arange(2, dtype=np.uint32))
    init = jax.jit(jax.vmap(trainer.init))
    run = jax.jit(jax.vmap(trainer.run, in_axes=(0, 0, None)), static_argnums=2)

    half, m1 = run(init(keys, hp), hp, 2)
    whole, m2 = run(half, hp, 2)
    save_program(tmp_path / "p", half, {k: np.asarray(v) for k, v in m1.items()}, env)
    back, metrics = restore_program(tmp_path / "p", jax.eval_shape(init, keys, hp), env)
    np.testing.assert_array_equal(metrics["env_steps"], np.asarray(m1["env_steps"]))
    resumed, m2b = run(back, hp, 2)
    jax.tree.map(np.testing.assert_array_equal, m2b, m2)
    assert_trees_equal(resumed, whole)

    small = compact.compact(env, half.env_state)
    assert _sizes(small) < _sizes(half.env_state) / (4 if env == "inverted_pendulum" else 1)


def test_a_state_of_another_task_is_refused():
    state = jax.eval_shape(jax.vmap(make_trainer(Config(env="pendulum")).env.reset),
                           jax.random.split(jax.random.key(0), 2))
    with pytest.raises(ValueError, match="is not an EnvState of cartpole"):
        compact.compact("cartpole", {"a": state, "b": state})


def test_a_whole_state_saved_before_still_restores_and_a_small_one_lacks_the_next_start(tmp_path, assert_trees_equal):
    from ppo_jax import checkpoint

    trainer = make_trainer(Config(env="cartpole", num_envs=4, num_steps=8, hidden_sizes=(8,)))
    hp = stack([HParams.make(), HParams.make()])
    keys = jax.vmap(jax.random.key)(np.arange(2, dtype=np.uint32))
    state = jax.jit(jax.vmap(trainer.init))(keys, hp)
    metrics = {"env_steps": np.zeros((2, 0))}
    save_program(tmp_path / "whole", state, metrics)
    back, _ = restore_program(tmp_path / "whole", jax.eval_shape(lambda: state), "cartpole")
    assert_trees_equal(back, state)
    save_program(tmp_path / "small", state, metrics, "cartpole")
    assert "next_start" in checkpoint.read(tmp_path / "whole")["env_state"]["info"]
    assert "next_start" not in checkpoint.read(tmp_path / "small")["env_state"]["info"]
