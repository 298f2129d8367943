"""experiments.evaluate: a run folder's saved policies played deterministically, checked against
a plain Python loop over the same episode, and its refusals."""
import csv

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs
from benchmarks.investigations import physics_by_action
from experiments import evaluate, sweep
from experiments.runner import restore_program
from ppo_jax import make_trainer, stack


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("eval") / "run"
    assert sweep.main(["classic", "--preset", "tiny", "--env", "pendulum", "--save-state", "--out", str(out)]) == 0
    return out


def _rows(folder):
    with open(folder / "eval.csv") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def restored(folder):
    """(trainer, TrainState, HParams, seeds) of the tiny pendulum folder's runs, restored by
    hand: state and hparams stacked over runs [R, ...], seeds in run order."""
    p = sweep.plan_of(["classic", "--preset", "tiny", "--env", "pendulum"])
    (key, index), = p.programs.items()
    trainer = make_trainer(p.configs[("pendulum", key)])
    hp = stack([p.hparams[i] for i in index])
    seeds = [p.runs[i]["seed"] for i in index]
    keys = jax.vmap(jax.random.key)(np.array(seeds, dtype=np.uint32))
    state, _ = restore_program(folder / "state" / "pendulum-0", jax.eval_shape(jax.vmap(trainer.init), keys, hp),
                               "pendulum")
    return trainer, state, hp, seeds


def _run(tree, i):
    return jax.tree.map(lambda x: x[i], tree)


def test_evaluate_matches_a_python_loop(folder, restored):
    assert evaluate.main([str(folder), "--episodes", "2", "--seed", "3"]) == 0
    rows = _rows(folder)
    assert [(r["run"], r["episode"]) for r in rows] == [("0", "0"), ("0", "1"), ("1", "0"), ("1", "1")]
    assert all(r["length"] == "200" for r in rows)  # Pendulum never terminates: the time limit

    # run 1, episode 1, by hand: the whole state restored, the run's slice, a step at a time
    trainer, state, hp, _ = restored
    state, hp = _run((state, hp), 1)
    task = envs.make("pendulum").env
    step = jax.jit(lambda s: task.step(s, jnp.clip(trainer.policy(state, s.obs, hp)[0], -2.0, 2.0)))
    s = task.reset(jax.random.split(jax.random.key(3), 2)[1])
    total = 0.0
    for _ in range(200):
        s = step(s)
        total += float(s.reward)
    assert float(rows[3]["return"]) == pytest.approx(total, rel=1e-5)


def test_evaluate_refuses_what_it_cannot_play(folder, tmp_path, capsys):
    assert evaluate.main([str(folder), "--gif", str(tmp_path / "x.gif")]) == 2
    assert "experiments.render draws our MJX tasks only, not pendulum" in capsys.readouterr().err
    assert evaluate.main([str(folder), "--episodes", "0"]) == 2
    assert "--episodes must be >= 1, got 0" in capsys.readouterr().err
    assert evaluate.main([str(tmp_path)]) == 2
    assert "no config.json there" in capsys.readouterr().err
    stateless = tmp_path / "stateless"
    stateless.mkdir()
    (stateless / "config.json").write_text((folder / "config.json").read_text())
    assert evaluate.main([str(stateless)]) == 2
    assert "no state/ folder" in capsys.readouterr().err


def test_physics_by_action_reads_each_saved_policy(folder, restored):
    """benchmarks/physics_by_action.py --policy: one program's policies, a member per run
    labelled by its seed, each member's params giving its own run's greedy action (the by-hand
    restore above), not the last run's."""
    (name, act, members), = physics_by_action.saved_policies(folder)
    trainer, state, hp, seeds = restored
    assert name == "pendulum" and [label for label, _ in members] == [f"policy seed {s}" for s in seeds]
    obs = jnp.array([[0.3, -0.9, 1.5], [-1.0, 0.0, -4.0]])
    for i, (_, params) in enumerate(members):
        np.testing.assert_array_equal(act(params, None, obs), trainer.greedy(_run(state, i), obs, _run(hp, i)))
    assert not np.array_equal(act(members[0][1], None, obs), act(members[1][1], None, obs))
