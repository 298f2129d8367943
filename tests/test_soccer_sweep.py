"""The soccer sweep end to end at a toy size: PPO trained on the runner, then paired episodes of
the trained, random and untrained policy in the run folder's result.json and result.md, equal when
`experiments.evaluate` plays the saved policy again; and the
runner's saved state, which --resume reads back, carrying the optimizer state."""
import csv
import dataclasses
import json

import jax
import numpy as np
import pytest

from experiments import evaluate, runner, sweep
from experiments.sweeps import soccer


# at this size no episode ends within a chunk: its metrics are NaN, with no numpy warning
@pytest.mark.slow
@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_train_then_play_paired_episodes(tmp_path):
    out = tmp_path / "soccer"
    assert sweep.main(["soccer", "--preset", "tiny", "--out", str(out), "--progress", "2", "--save-state"]) == 0
    result = json.loads((out / "result.json").read_text())
    (program,) = result["programs"]
    assert program["env"] == "soccer_walker2d" and program["env_steps_trained"] == 32 and program["seeds"] == [0]
    assert result["episodes"] == 2 and result["versions"]["mujoco-mjx"]
    policies = program["policies"]
    assert set(policies) == {"trained", "random", "untrained"}
    for stats in policies.values():
        assert 1 <= stats["length"]["mean"] <= 50 and np.isfinite(stats["ball_progress"]["mean"])  # the preset's limit
        assert 0 <= stats["fell"]["mean"] + stats["scored"]["mean"] <= 1
    assert policies["trained"] != policies["untrained"]  # trained two iterations
    paired = program["trained_minus_random_ball_progress"]["mean"]
    assert paired == pytest.approx(policies["trained"]["ball_progress"]["mean"]
                                   - policies["random"]["ball_progress"]["mean"], abs=1e-6)
    md = (out / "result.md").read_text()
    assert "| trained |" in md and "Trained − random, paired per start" in md
    assert md in (out / "summary.md").read_text()

    # the saved policy evaluated again from the folder (as on another machine): the same episodes
    assert evaluate.main([str(out), "--episodes", "2"]) == 0
    again = json.loads((out / "result.json").read_text())
    assert again["programs"][0]["policies"] == policies
    # its own episodes (seed 0, 2 episodes) are the trained policy's of result.json: the same program
    rows = list(csv.DictReader((out / "eval.csv").open()))
    assert len(rows) == 2 and set(rows[0]) >= {"return", "length", "ball_progress", "scored"}
    for name in ("ball_progress", "scored", "return", "length"):
        mean = np.mean([float(r[name]) for r in rows])
        assert mean == pytest.approx(policies["trained"][name]["mean"], rel=1e-6, abs=1e-9), name

    # the same policy from the same starts plays the same episodes: untrained as "trained" too
    p = sweep.plan_of(["soccer", "--preset", "tiny"])
    trainer, initial, hp = runner.initial_state(p, "soccer_walker2d", ())
    same = soccer.play_policies(trainer, initial, initial, hp, jax.random.key(0), 2)
    for name in ("ball_progress", "length", "return", "fell"):
        np.testing.assert_array_equal(same["trained"][name], same["untrained"][name])
        assert np.mean(same["untrained"][name]) == pytest.approx(policies["untrained"][name]["mean"], rel=1e-6, abs=1e-9)


def test_saved_program_state_round_trip_carries_the_optimizer_state(tmp_path, tiny_trainer, tiny_default,
                                                                   assert_trees_equal):
    """What --resume reads back of a trained state (here TINY's cartpole after 4 iterations) into
    the structure of a fresh one: every field, Adam's step counts included."""
    hp, trained, metrics = tiny_default
    runner.save_program(tmp_path / "cartpole-0", trained, {k: np.asarray(v)[None] for k, v in metrics.items()})
    fresh = jax.eval_shape(tiny_trainer.init, jax.random.key(1), hp)
    back, back_metrics = runner.restore_program(tmp_path / "cartpole-0", fresh)
    for field in dataclasses.fields(trained):
        assert_trees_equal(getattr(back, field.name), getattr(trained, field.name))
    counts = [int(leaf) for path, leaf in jax.tree_util.tree_flatten_with_path(back.opt_state)[0]
              if getattr(path[-1], "name", getattr(path[-1], "key", None)) == "count"]
    # Adam's steps: 4 iterations x 2 epochs x 2 minibatches
    assert counts and set(counts) == {16} and int(back.iteration) == 4
    np.testing.assert_array_equal(back_metrics["env_steps"], np.asarray(metrics["env_steps"])[None])
