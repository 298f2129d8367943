"""The fast physics profiles: what each changes in the model, the drift benchmark's resynced
comparison (MuJoCo's C library), unnamed bodies in exclusions, and the learning comparison's
verdict from hand-written run folders. No program compiles."""
import json

import mujoco
import pytest

import envs
from benchmarks import physics_drift, physics_learning
from envs.mujoco_base import EULER, SOLVER_4, load_model

PROFILED = physics_drift.FAITHFUL  # every Gymnasium-faithful MJX task has a fast profile


@pytest.mark.parametrize("name", PROFILED)
def test_fast_changes_only_the_listed_options_and_pairs(name):
    faithful, fast = envs.make(name).env, envs.make(name, physics="fast").env
    profile = type(fast).fast
    changed = {f for f in ("integrator", "iterations", "ls_iterations", "solver", "tolerance", "cone")
               if getattr(fast.mj_model.opt, f) != getattr(faithful.mj_model.opt, f)}
    assert changed <= set(profile.options)
    for field, value in profile.options.items():
        assert getattr(fast.mj_model.opt, field) == value
    assert fast.mj_model.nexclude == faithful.mj_model.nexclude + len(profile.exclude)
    # the same task otherwise: bodies, joints, actuators, timestep, frame skip
    for size in ("nq", "nv", "nu", "nbody", "ngeom"):
        assert getattr(fast.mj_model, size) == getattr(faithful.mj_model, size)
    assert fast.mj_model.opt.timestep == faithful.mj_model.opt.timestep and fast.frame_skip == faithful.frame_skip


def test_rk4_tasks_get_euler_and_every_task_the_solver_cap():
    for name in PROFILED:
        faithful = envs.make(name).env.mj_model
        options = type(envs.make(name).env).fast.options
        assert {k: options[k] for k in SOLVER_4} == SOLVER_4
        if faithful.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4:
            assert options["integrator"] == EULER["integrator"], name


def test_unnamed_bodies_are_excluded_by_their_census_name():
    from benchmarks.contact_census import candidate_pairs

    full, m = load_model("thrower.xml"), load_model("thrower.xml", (("body10", "goal"),))
    assert mujoco.mj_id2name(full, mujoco.mjtObj.mjOBJ_BODY, 10) is None  # unnamed in the XML
    goal = full.body("goal").id
    assert set(candidate_pairs(full)) - set(candidate_pairs(m)) == {tuple(sorted((10, goal)))}
    with pytest.raises(ValueError, match="'body99'.*no such body in thrower.xml"):
        load_model("thrower.xml", (("body99", "goal"),))


def test_drift_is_zero_for_a_change_that_does_nothing_and_not_for_euler():
    """Inverted pendulum: the solver never needs more than 2 iterations, so the cap at 4 steps
    bit for bit as the faithful model from every resynced state; Euler for RK4 does not."""
    row = physics_drift.drift("inverted_pendulum", episodes=1, steps=30)
    v = row["variants"]
    assert row["env_steps"] == 30 and v["faithful"]["solver_niter"]["max"] <= 4
    assert v["solver_4"]["error"]["max"] == 0.0
    assert v["euler"]["error"]["max"] > 1e-6
    assert v["fast"]["error"] == v["euler"]["error"]  # fast = Euler + the cap, which changes nothing here


def _folder(path, finals, episodes=60, diverged=()):
    """A run folder whose run r finished `episodes` episodes of return finals[r] in its last
    iteration; the runs in `diverged` are marked diverged."""
    path.mkdir()
    (path / "config.json").write_text(json.dumps({"complete": True}))
    lines = ["run,diverged,episode_return,episodes"]
    for r, f in enumerate(finals):
        d = int(r in diverged)
        lines += [f"{r},{d},0.0,5", f"{r},{d},{f},{episodes}"]
    (path / "metrics.csv").write_text("\n".join(lines) + "\n")


def test_learning_verdict_from_final_returns(tmp_path):
    verdict = lambda task, measure="final": physics_learning.compare(task, tmp_path)[measure]["fast_minus_faithful"]["verdict"]
    _folder(tmp_path / "hopper-faithful", [100.0, 110.0, 120.0])
    _folder(tmp_path / "hopper-fast", [101.0, 109.0, 121.0])
    row = physics_learning.compare("hopper", tmp_path)
    assert row["final"]["faithful"]["runs"] == [100.0, 110.0, 120.0] and row["final"]["faithful"]["mean"] == 110.0
    assert row["training_mean"]["faithful"]["runs"] == [50.0, 55.0, 60.0]  # the two iterations' returns, 0 and final
    d = row["final"]["fast_minus_faithful"]
    assert d["difference"] == pytest.approx(1 / 3) and d["pairs"] == 3  # seed by seed: +1, −1, +1
    assert verdict("hopper") == "no difference found" and verdict("hopper", "training_mean") == "no difference found"
    # a shift of 2 on seeds 20 apart: Welch cannot see it, the paired test does
    _folder(tmp_path / "ant-faithful", [100.0, 120.0, 140.0, 160.0])
    _folder(tmp_path / "ant-fast", [102.5, 121.5, 142.0, 162.0])
    d = physics_learning.compare("ant", tmp_path)["final"]["fast_minus_faithful"]
    assert d["ci95"][0] > 0 and d["welch"]["ci95"][0] < 0 < d["welch"]["ci95"][1] and verdict("ant") == "different"
    # every seed at the same return (InvertedPendulum's 1000 on both): no interval, the difference decides
    _folder(tmp_path / "ip-faithful", [1000.0] * 3)
    _folder(tmp_path / "ip-fast", [1000.0] * 3)
    assert verdict("ip") == "no difference found"
    _folder(tmp_path / "idp-faithful", [1000.0, 900.0, 800.0])
    _folder(tmp_path / "idp-fast", [990.0, 890.0, 790.0])
    assert verdict("idp") == "different"
    _folder(tmp_path / "one-faithful", [1000.0] * 3, diverged=(1, 2))  # one seed left
    _folder(tmp_path / "one-fast", [1000.0] * 3)
    assert verdict("one") == "inconclusive"


def test_learning_benchmark_writes_every_comparison_of_its_folder_as_strict_json(tmp_path, capsys):
    """A task's comparison made by an earlier command stays in physics_learning.json; every seed
    alike (no interval) is written as null, not NaN."""
    _folder(tmp_path / "hopper-faithful", [100.0, 110.0, 120.0])
    _folder(tmp_path / "hopper-fast", [101.0, 109.0, 121.0])
    _folder(tmp_path / "ant-faithful", [1000.0] * 3)
    _folder(tmp_path / "ant-fast", [1000.0] * 3)
    _folder(tmp_path / "swimmer-faithful", [1.0] * 3)  # one profile only: not compared
    assert physics_learning.main(["hopper", "--out", str(tmp_path)]) == 0
    text = (tmp_path / "physics_learning.json").read_text()
    saved = json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in the JSON"))
    assert [r["task"] for r in saved["results"]] == ["hopper", "ant"] and saved["pending"] == []
    assert saved["results"][1]["final"]["fast_minus_faithful"]["ci95"] == [None, None]
    assert "ant, final return" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [(["cartpole"], "cartpole has no 'fast' physics profile"),
                                          (["reacher", "--preset", "bogus"], "unknown preset 'bogus' for sweep "
                                           "'classic'; known presets: quick, paper, tiny")])
def test_learning_benchmark_refuses_bad_input_before_any_folder(argv, message, tmp_path, capsys):
    with pytest.raises(SystemExit):
        physics_learning.main([*argv, "--out", str(tmp_path / "out")])
    assert message in capsys.readouterr().err and not (tmp_path / "out").exists()


def test_env_throughput_refuses_fast_for_a_task_without_one(capsys):
    from benchmarks import env_throughput

    with pytest.raises(SystemExit):
        env_throughput.main(["soccer_walker2d", "--physics", "fast", "--out", "unused"])
    assert "soccer_walker2d has no 'fast' physics profile" in capsys.readouterr().err


def test_the_saved_state_of_a_fast_task_keeps_its_own_shapes():
    """Striker's fast model collides fewer pairs, so its contact arrays are shorter: a saved
    state is cut and rebuilt by the fast model's layout, not the faithful one's."""
    import jax

    from envs import compact

    state = jax.eval_shape(envs.make("striker", physics="fast").reset, jax.random.key(0))
    shapes = lambda s: [x.shape for x in jax.tree.leaves(s)]
    back = compact.expand("striker", compact.compact("striker", state, "fast"), "fast")
    assert shapes(back) == shapes(state)
    faithful = jax.eval_shape(envs.make("striker").reset, jax.random.key(0))
    assert shapes(faithful) != shapes(state)
