"""A saved TrainState, normalizer statistics included, restores exactly and trains on identically."""
import jax
import numpy as np

from ppo_jax import Config, HParams, checkpoint, make_trainer


def test_save_restore_resume(tmp_path, assert_trees_equal):
    cfg = Config(env="pendulum", num_envs=4, num_steps=16, num_minibatches=2, num_epochs=2,
                 total_env_steps=4 * 16 * 4, hidden_sizes=(16,))
    trainer = make_trainer(cfg)
    hp = HParams.make(norm_obs=1, scale_reward=1)
    run = jax.jit(trainer.run, static_argnums=2)
    state, _ = run(trainer.init(jax.random.key(3), hp), hp, 2)
    assert float(state.obs_stats.count) > 100  # the statistics have absorbed two rollouts

    checkpoint.save(tmp_path / "state", state)
    restored = checkpoint.restore(tmp_path / "state", state)
    assert_trees_equal(restored, state)
    _, m1 = run(state, hp, 2)
    _, m2 = run(restored, hp, 2)
    jax.tree.map(np.testing.assert_array_equal, m1, m2)


def test_zero_size_leaves_round_trip(tmp_path):
    """orbax refuses zero-size arrays; an MJX task without actuator state has data.act of shape
    [..., 0] (Hopper-v5, say), so the state of any faithful task has one. It comes back, shaped."""
    tree = {"act": np.zeros((8, 0), np.float32), "qpos": np.arange(6.0, dtype=np.float32).reshape(2, 3),
            "key": jax.random.key(5), "step": (np.int32(7),)}
    checkpoint.save(tmp_path / "s", tree)
    back = checkpoint.restore(tmp_path / "s", jax.eval_shape(lambda: tree))
    assert back["act"].shape == (8, 0) and back["act"].dtype == np.float32
    np.testing.assert_array_equal(back["qpos"], tree["qpos"])
    np.testing.assert_array_equal(jax.random.key_data(back["key"]), jax.random.key_data(tree["key"]))
    assert int(back["step"][0]) == 7


def test_a_zero_size_field_only_one_side_has_does_not_stop_a_whole_restore(tmp_path):
    """mujoco-mjx 4.1's Data has `plastic` of shape [..., 0], which 3.17's lacks; both store the
    same non-empty leaves, so a whole state saved under one restores under the other (a run
    resumed on a machine with the other version), and the empty field comes back shaped."""
    old = {"data": {"qpos": np.arange(4.0, dtype=np.float32)}}
    new = {"data": {"qpos": np.zeros(4, np.float32), "plastic": np.zeros((4, 0), np.float32)}}
    checkpoint.save(tmp_path / "old", old)
    back = checkpoint.restore(tmp_path / "old", jax.eval_shape(lambda: new))
    np.testing.assert_array_equal(back["data"]["qpos"], old["data"]["qpos"])
    assert back["data"]["plastic"].shape == (4, 0)
    checkpoint.save(tmp_path / "new", {"data": {"qpos": np.ones(4, np.float32), "plastic": np.zeros((4, 0), np.float32)}})
    np.testing.assert_array_equal(checkpoint.restore(tmp_path / "new", old)["data"]["qpos"], np.ones(4))


def test_fields_restore_by_name_from_a_differently_shaped_state(tmp_path):
    """A state saved where the env's library kept other fields (another MJX version, say):
    its params come back by name with fields=("params",); the rest is filled with zeros."""
    saved = {"params": {"w": np.arange(6.0, dtype=np.float32).reshape(2, 3)}, "env_state": {"old": np.ones(4)}}
    checkpoint.save(tmp_path / "s", saved)
    like = {"params": {"w": np.zeros((2, 3), np.float32)}, "env_state": {"new": np.zeros(5, np.float32)}}
    back = checkpoint.restore(tmp_path / "s", like, fields=("params",))
    np.testing.assert_array_equal(back["params"]["w"], saved["params"]["w"])
    np.testing.assert_array_equal(back["env_state"]["new"], np.zeros(5))
    try:
        checkpoint.restore(tmp_path / "s", like)
    except Exception as e:  # orbax names the mismatch
        assert "new" in str(e) or "old" in str(e)
    else:
        raise AssertionError("a whole-state restore into another structure must fail")


def test_keep_copies_the_chosen_fields_only(tmp_path):
    """A policy kept apart from its TrainState: params and normalizer come back equal, the
    env state is gone from the copy, and a field the checkpoint lacks is named in the error."""
    saved = {"params": {"w": np.arange(6.0, dtype=np.float32).reshape(2, 3)},
             "obs_stats": {"mean": np.full(3, 0.5, np.float32)}, "env_state": {"qpos": np.ones((64, 7))}}
    checkpoint.save(tmp_path / "s", saved)
    checkpoint.keep(tmp_path / "s", tmp_path / "k", fields=("params", "obs_stats"))
    like = jax.eval_shape(lambda: saved)
    back = checkpoint.restore(tmp_path / "k", like, fields=("params", "obs_stats"))
    np.testing.assert_array_equal(back["params"]["w"], saved["params"]["w"])
    np.testing.assert_array_equal(back["obs_stats"]["mean"], saved["obs_stats"]["mean"])
    try:
        checkpoint.restore(tmp_path / "k", like, fields=("env_state",))
    except ValueError as e:
        assert "env_state/qpos" in str(e)
    else:
        raise AssertionError("the kept copy must not hold env_state")
    try:
        checkpoint.keep(tmp_path / "s", tmp_path / "k2", fields=("params", "returns"))
    except ValueError as e:
        assert "returns" in str(e) and "env_state" in str(e)
    else:
        raise AssertionError("keeping a field the checkpoint lacks must fail")
