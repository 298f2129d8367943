"""The benchmarks' measuring functions run end to end at a toy size on the CPU (no timing is
checked: the figures come from running them on a GPU), and `python -m benchmarks` writes and
indexes its results folders."""
import importlib
import json
import math

import jax
import numpy as np
import pytest

from ppo_jax import Config, HParams


@pytest.mark.parametrize("wrapped", [False, True])
def test_env_throughput_row(wrapped):
    row = importlib.import_module("benchmarks.env_throughput").throughput("inverted_pendulum", num_envs=4, steps=3, repeats=1, wrapped=wrapped)
    assert row["env"] == "inverted_pendulum" and row["wrapped"] is wrapped and row["num_envs"] == 4
    assert math.isfinite(row["env_steps_per_s"]) and row["env_steps_per_s"] > 0
    assert row["env_steps_per_s"] == pytest.approx(4 * 3 / row["best_run_s"])
    assert min(row["lower_s"], row["compile_s"], row["first_run_s"]) > 0


def test_kinematic_chain_row():
    bench = importlib.import_module("benchmarks.investigations.kinematic_chain")
    mj_model = bench.mujoco.MjModel.from_xml_string(bench.chain_xml(3))
    assert (mj_model.nbody, mj_model.njnt) == (4, 3)  # the world and a chain of three
    assert list(mj_model.body_parentid) == [0, 0, 1, 2]
    assert bench.tree_depth(mj_model) == 3
    row = bench.kinematics_time(mj_model, repeats=2)
    assert row["depth"] == 3 and row["bodies"] == 3
    assert row["compile_s"] > 0 and row["call_s"] > 0 and row["hlo_lines"] > 0


def test_vmapped_orthogonal_inits_finish(capsys):
    """Eight independent vmapped QRs per program, in a child process: flax's initializer can
    deadlock on a 2-core CPU under jaxlib 0.10 (benchmarks/investigations/README.md); ppo_jax's
    must finish."""
    assert importlib.import_module("benchmarks.investigations.lapack_deadlock").main(["ppo_jax", "--programs", "2", "--timeout", "150"]) == 0
    assert "2/2 programs finished" in capsys.readouterr().out


def test_sweep_run_row():
    row = importlib.import_module("benchmarks.throughput").sweep_run("cartpole", runs=2, iterations=1)
    assert row["runs"] == 2 and row["total_envs"] == 128
    assert row["compile_s"] > 0 and math.isfinite(row["env_steps_per_s"]) and row["env_steps_per_s"] > 0


def test_large_run_row():
    row = importlib.import_module("benchmarks.large_run").large_run("cartpole", num_envs=4, total_steps=256, devices=1)
    assert row["devices"] == 1 and row["num_envs"] == 4 and row["total_env_steps"] == 256
    assert math.isfinite(row["steady_env_steps_per_s"]) and row["steady_env_steps_per_s"] > 0
    assert row["first_chunk_s"] > 0 and math.isfinite(row["final_return"])


def test_determinism_compare_names_what_differs():
    """Hand-made metrics tables: equal cells (NaN too) are not differences; a changed cell is
    reported with its largest |diff| and first place; tables of another plan are refused."""
    compare = importlib.import_module("benchmarks.determinism").compare
    base = [{"run": "0", "seed": "0", "variant": "v", "env": "e", "env_steps": "2048",
             "episode_return": "nan", "policy_loss": "0.5", "value_loss": "1.0"},
            {"run": "0", "seed": "0", "variant": "v", "env": "e", "env_steps": "4096",
             "episode_return": "10.0", "policy_loss": "0.25", "value_loss": "2.0"}]
    assert compare(base, [dict(r) for r in base]) == {}
    other = [dict(r) for r in base]
    other[1]["policy_loss"] = "0.125"
    other[1]["value_loss"] = "2.0000"  # same number, other text
    assert compare(base, other) == {"policy_loss": {"max_abs_diff": 0.125, "first_run": 0,
                                                    "first_env_steps": 4096, "rows": 1}}
    with pytest.raises(ValueError, match="same plan"):
        compare(base, base[:1])


def test_physics_by_action_rows(tmp_path, capsys):
    """Inverted pendulum, zero actions from the start distribution (|angle| <= 0.01): three steps
    cannot tip it past Gymnasium's 0.2 rad, so every env-step is alive; random actions may not be."""
    bench = importlib.import_module("benchmarks.investigations.physics_by_action")
    assert bench.main(["inverted_pendulum", "--envs", "2", "--steps", "3", "--repeats", "1", "--out", str(tmp_path)]) == 0
    import jax
    saved = json.loads((tmp_path / "physics_by_action.json").read_text())
    assert saved["versions"]["jax"] == jax.__version__ and saved["versions"]["mujoco-mjx"]  # what the figures ran on
    rows = {r["actions"]: r for r in saved["rows"]}
    assert set(rows) == {"uniform", "gaussian", "zero"} and rows["zero"]["alive"] == 1.0
    assert all(r["env_steps_per_s"] == pytest.approx(2 * 3 / r["seconds"]) for r in rows.values())
    assert all(0 <= r["alive"] <= 1 for r in rows.values())


def test_physics_by_action_saved_policies(tmp_path, monkeypatch):
    """--policy with the committed Hopper-v5 run (8 seeds, trained on an H200): a row
    per seed, all eight through one rollout program (random sources left out); two steps from
    the start distribution cannot end an episode (healthy z > 0.7, from 1.25)."""
    from pathlib import Path

    bench = importlib.import_module("benchmarks.investigations.physics_by_action")
    make, made = bench.make_rollout, []
    monkeypatch.setattr(bench, "SOURCES", ())
    monkeypatch.setattr(bench, "make_rollout", lambda *a: made.append(a) or make(*a))
    folder = Path(__file__).parents[1] / "benchmarks/results/classic_hopper/h200-2026-12-16"
    assert bench.main(["hopper", "--envs", "2", "--steps", "2", "--repeats", "1", "--policy", str(folder),
                       "--out", str(tmp_path)]) == 0
    rows = json.loads((tmp_path / "physics_by_action.json").read_text())["rows"]
    assert [r["actions"] for r in rows] == [f"policy seed {i}" for i in range(8)]
    assert len(made) == 1 and all(r["task"] == "hopper" and r["alive"] == 1.0 for r in rows)


@pytest.mark.parametrize("argv, message", [(["cartpole"], "only ppo_jax's own MJX tasks"),
                                          (["nosuchtask"], "unknown env 'nosuchtask'"),
                                          (["hopper", "--envs", "0"], "--envs 0: must be at least 1")])
def test_physics_by_action_bad_input(argv, message, capsys):
    with pytest.raises(SystemExit):
        importlib.import_module("benchmarks.investigations.physics_by_action").main(argv)
    assert message in capsys.readouterr().err


def test_iteration_flops_hand_derived():
    """Wide layers, so that the dots are nearly all of the arithmetic: a forward of the
    3→256→256→256→1 value network is 2·(3·256 + 2·256² + 256) FLOPs a sample, and a
    minibatch step (forward and backward of both networks) about three forwards, plus Adam's
    few FLOPs per parameter."""
    from ppo_jax import Config, HParams

    bench = importlib.import_module("benchmarks.iteration_flops")
    cfg = Config(env="pendulum", num_envs=16, num_steps=8, num_minibatches=4, num_epochs=3,
                 hidden_sizes=(256,) * 3, total_env_steps=128)
    rows = {r["part"]: r for r in bench.parts(cfg, HParams.make())}
    assert [rows[p]["runs"] for p in ("rollout policy", "GAE values", "minibatch step", "epoch KL check",
                                      "batch KL")] == [8, 2, 12, 3, 1]
    value_fwd = 2 * (3 * 256 + 2 * 256 ** 2 + 256)
    assert rows["GAE values"]["gflop_each"] * 1e9 == pytest.approx(128 * value_fwd, rel=0.03)
    policy_fwd = 2 * (3 * 256 + 2 * 256 ** 2 + 256 * 1)  # the same widths, a mean head of 1
    step = rows["minibatch step"]["gflop_each"] * 1e9 / (128 // 4)
    assert 2.9 < step / (value_fwd + policy_fwd) < 3.6
    assert all(r["gflop"] == pytest.approx(r["runs"] * r["gflop_each"]) for r in rows.values())


@pytest.mark.parametrize("argv, message", [(["--train-rate", "5"], "go together"),
                                           (["--train-rate", "5", "--raw-rate", "4"], "0 < --train-rate < --raw-rate")])
def test_iteration_flops_bad_input(argv, message, capsys):
    with pytest.raises(SystemExit):
        importlib.import_module("benchmarks.iteration_flops").main(argv)
    assert message in capsys.readouterr().err


def test_runner_writes_a_folder_with_its_record_and_the_index(tmp_path, monkeypatch):
    """A one-step part into <out>/<part>/cpu-<date>/: the step's own JSON, its output, run.json
    naming the card, versions, commit and command; a second run gets a -2 folder; the index lists
    both. The step is the cheapest benchmark to compile: the kinematics of a chain of two bodies."""
    from benchmarks import index, parts, runner

    step = parts.Step("investigations.kinematic_chain", ("--depths", "2", "--tasks", "", "--repeats", "1"))
    monkeypatch.setitem(parts.PARTS, "toy", parts.Part("a toy figure", (step,)))
    first = runner.run_part("toy", tmp_path, command="python -m benchmarks run toy")
    assert first.parent == tmp_path / "toy" and first.name.startswith("cpu-")
    record = json.loads((first / "run.json").read_text())
    assert record["part"] == "toy" and record["platform"] == "cpu" and record["figure"] == "a toy figure"
    assert record["versions"]["jax"] and record["command"] == "python -m benchmarks run toy"
    assert record["steps"][0]["returncode"] == 0 and "--out" in record["steps"][0]["command"]
    rows = json.loads((first / "kinematic_chain.json").read_text())["results"]
    assert [r["model"] for r in rows] == ["chain 2"] and "chain 2" in (first / "output.txt").read_text()
    second = runner.run_part("toy", tmp_path)
    assert second.name == first.name + "-2"
    text = index.write_index(tmp_path).read_text()
    assert f"[toy/{first.name}](toy/{first.name}/)" in text and f"toy/{second.name}" in text


@pytest.mark.parametrize("platform, kind, slug", [("gpu", "NVIDIA H100 80GB HBM3", "h100"), ("gpu", "NVIDIA H200", "h200"),
                                                  ("cpu", "cpu", "cpu"), ("tpu", "TPU v5 lite", "tpu-v5-lite")])
def test_card_slug(platform, kind, slug):
    from benchmarks.runner import card_slug
    assert card_slug(platform, kind) == slug


def test_cli_refuses_an_unknown_part(capsys):
    from benchmarks.__main__ import main
    with pytest.raises(SystemExit):
        main(["run", "nosuch"])
    assert "unknown part 'nosuch'; choose from ant," in capsys.readouterr().err


def test_committed_results_are_indexed():
    """Every committed results folder has a run.json, and README.md is what `index` writes from them."""
    from pathlib import Path

    from benchmarks import index
    root = Path(__file__).parents[1] / "benchmarks/results"
    folders = {p.parent for p in root.glob("*/*/run.json")}
    assert folders and folders == {p for p in root.glob("*/*") if p.is_dir()}
    assert (root / "README.md").read_text() == index.render(index.rows(root))


def test_time_to_score_helpers_and_variants():
    tts = importlib.import_module("benchmarks.time_to_score")
    steps, times, returns = [0, 10, 20, 30], [1.0, 2.0, 3.0, 4.0], [5.0, 50.0, 120.0, 90.0]
    assert tts.first_reach(steps, times, returns, 100.0) == {"step": 20, "s": 3.0}
    assert tts.first_reach(steps, times, returns, 121.0) == {"step": None, "s": None}
    # the evaluation nearest each milestone; none past 1.05 × the last step
    assert tts.returns_at(steps, returns, (9, 31, 40)) == {"9": {"step": 10, "return": 50.0},
                                                             "31": {"step": 30, "return": 90.0}}
    # Ant's grid: an evaluation every 3 iterations of 327,680 steps, 21 times; ppo_jax's run and
    # the steps Brax is given (with num_evals = chunks + 1) both end at 20,643,840
    assert tts.eval_grid(20_000_000, 21, 327_680) == (3, 21)
    full, _ = tts.ppo_config("brax_ant", 20_000_000, 21, False)
    assert (full.eval_every, full.total_env_steps) == (3, 20_643_840)
    tiny = tts.TINY_BRAX
    assert tiny["batch_size"] * tiny["num_minibatches"] * tiny["unroll_length"] == \
        tts.ppo_config("brax_ant", 2_000, 21, True)[0].batch_size  # the tiny run's grids agree too
    base_cfg, base_hp = tts.ppo_config("brax_ant", 2_000, 3, True)
    cfg, hp = tts.ppo_config("brax_ant", 2_000, 3, True, "brax_like_tanh")
    assert (base_cfg.action_dist, cfg.action_dist) == ("gaussian", "tanh_gaussian")
    assert cfg.replace(action_dist="gaussian") == base_cfg
    assert float(hp.silu) == 1.0 and float(hp.reward_scale) == 10.0 and float(base_hp.silu) == 0.0
    # Brax's unroll length of each task: Ant 5, Humanoid 10 (80 steps per env, 32 minibatches)
    for env, length in (("brax_ant", 5), ("brax_humanoid", 10)):
        unroll, _ = tts.ppo_config(env, 20_000_000, 21, False, "brax_like_unroll")
        assert (unroll.gae_unroll, unroll.action_dist) == (length, "tanh_gaussian")
        every, every_hp = tts.ppo_config(env, 20_000_000, 21, False, "brax_like_all")
        assert every == unroll and float(every_hp.ortho_init) == 0.0 and float(every_hp.adam_eps) == np.float32(1e-8)
        adv, adv_hp = tts.ppo_config(env, 20_000_000, 21, False, "brax_like_adv")
        assert adv == every and adv_hp.to_json() == {**every_hp.to_json(), "next_target": 1.0, "trunc_bootstrap": 0.0}
        norm, norm_hp = tts.ppo_config(env, 20_000_000, 21, False, "brax_like_norm")
        assert norm == adv and norm_hp.to_json() == {**adv_hp.to_json(), "obs_stats_first": 1.0, "obs_clip": None}
    with pytest.raises(SystemExit):
        tts.main(["--tiny", "--variants", "brax_config,brax_likeness"])


def test_throughput_trains_the_variant_time_to_score_measures(capsys):
    """The throughput and large-run benchmarks default to brax_like_norm, the variant whose eval
    return time_to_score sets beside Brax PPO's; bad names are refused before anything compiles."""
    bc = importlib.import_module("benchmarks.brax_config")
    tts = importlib.import_module("benchmarks.time_to_score")
    throughput = importlib.import_module("benchmarks.throughput")
    assert bc.DEFAULT_VARIANT == "brax_like_norm"
    cfg_kw, hp_kw = bc.brax_config("brax_humanoid")
    cfg, hp = tts.ppo_config("brax_humanoid", 20_000_000, 21, False, "brax_like_norm")
    assert cfg == Config(env="brax_humanoid", **cfg_kw, **tts.EVAL, eval_every=cfg.eval_every,
                         total_env_steps=cfg.total_env_steps)
    assert HParams.make(**hp_kw).to_json() == hp.to_json()
    assert (cfg_kw["gae_unroll"], cfg_kw["num_epochs"], hp_kw["ent_coef"]) == (10, 8, 1e-3)
    assert bc.brax_config("brax_ant", "brax_config") == bc.BRAX_CONFIGS["brax_ant"]
    with pytest.raises(ValueError, match="brax_like_nrom"):
        bc.variant_changes("brax_ant", "brax_like_nrom")
    for argv, message in ((["--variant", "brax_like_nrom"], "--variant: variant 'brax_like_nrom' is not one of"),
                          (["--parts", "train", "--train-envs", "brax_ant,hopper"], "hopper has no Brax config")):
        with pytest.raises(SystemExit):
            throughput.main(argv)
        assert message in capsys.readouterr().err
    with pytest.raises(SystemExit):
        importlib.import_module("benchmarks.large_run").main(["--variant", "brax_like_nrom"])
    assert "'brax_like_nrom' is not one of brax_config" in capsys.readouterr().err
    assert bc.variants_arg("none") == [] and bc.variants_arg("brax_config,brax_like") == ["brax_config", "brax_like"]


def test_brax_variants_configs_and_refusals():
    bench = importlib.import_module("benchmarks.investigations.brax_variants")
    gauss, _ = bench.variant_config("brax_ant", "brax_like", 128, 62)
    tanh, hp = bench.variant_config("brax_ant", "brax_like_tanh", 128, 62)
    assert (gauss.action_dist, tanh.action_dist) == ("gaussian", "tanh_gaussian")
    # Brax's 80 steps per env and 32 minibatches on 128 envs; evaluations at iterations 31 and 62
    assert (tanh.num_steps, tanh.num_minibatches, tanh.num_iterations, tanh.eval_every) == (80, 32, 62, 31)
    assert (tanh.eval_envs, tanh.eval_steps) == (128, 1000) and float(hp.reward_scale) == 10.0
    unroll, _ = bench.variant_config("brax_ant", "brax_like_unroll", 128, 62)
    assert unroll == tanh.replace(gae_unroll=5)
    for argv in (["--variants", "brax_like,gaussian"], ["--seeds", "1"]):
        with pytest.raises(SystemExit):
            bench.main(argv)


def _tts_piece(path, brax_seeds=(), ppo=(), card="NVIDIA H200", brax_steps=2880):
    """A time_to_score.json of the tiny grid (2,000 steps, 3 evaluations) with made-up runs; Brax
    PPO is given the grid's 2,880 steps (3 chunks of 6 iterations of 160)."""
    steps = [0, 1040, 2080]
    brax = [{"env": "ant", "steps": brax_steps, "wall_s": 10.0 * s, "steady_env_steps_per_s": 1.0,
             "final_eval_return": ret[-1], "curve": [list(p) for p in zip(steps, ret)],
             "times_s": [1.0, 2.0, 3.0], "settings": {"seed": s}} for s, ret in brax_seeds]
    rows = [{"variant": "brax_like_all", "seeds": len(ret[0]), "setup_s": 1.0, "compile_s": 5.0, "wall_s": 9.0, "eval_s": 0.1,
             "returns_at": {}, "final_eval_return": {"mean": float(np.mean(ret[-1])), "per_seed": ret[-1]},
             "curve": {"steps": steps[1:] + [3120], "times_s": [6.0, 7.0, 8.0], "eval_return": ret}} for ret in ppo]
    doc = {"env": "brax_ant", "device_kind": card, "args": {"steps": 2000, "evals": 3, "tiny": True},
           "brax_ppo": {"runs": brax} if brax else None, "ppo_jax": rows}
    path.write_text(json.dumps(doc))
    return str(path)


def test_time_to_score_budget_starts_only_the_runs_that_fit(tmp_path, capsys):
    tts = importlib.import_module("benchmarks.time_to_score")
    brax = {1: {"wall_s": 100.0}, 2: {"wall_s": 120.0}}
    ppo = {("brax_like_all", 3): {"seeds": 3, "setup_s": 2.0, "wall_s": 150.0, "total_s": 200.0},
           ("brax_like_adv", 1): {"seeds": 1, "setup_s": 1.0, "wall_s": 50.0}}  # a row from before total_s
    assert tts.expected_seconds(("brax", 3), brax, ppo) == pytest.approx(132.0)  # the slowest, 10% over
    assert tts.expected_seconds(("brax_like_norm", 3), brax, ppo) == pytest.approx(220.0)
    assert tts.expected_seconds(("brax_like_norm", 1), brax, ppo) == pytest.approx(1.1 * (1.0 + 50.0 + 60.0))
    assert tts.expected_seconds(("brax_like_norm", 8), brax, ppo) is None
    assert tts.expected_seconds(("brax_like_norm", 2), brax, ppo) == pytest.approx(220.0)  # the 3-seed row bounds it
    assert tts.fits(("brax", 3), brax, ppo, 140.0, first=False)
    assert not tts.fits(("brax", 3), brax, ppo, 130.0, first=True)
    # no estimate: only as a call's first run; no budget: everything
    assert tts.fits(("brax_like_norm", 8), brax, ppo, 1.0, first=True)
    assert not tts.fits(("brax_like_norm", 8), brax, ppo, 1e6, first=False)
    assert tts.fits(("brax", 3), {}, {}, None, first=False)
    # a piece on this card: Brax seed 2 (11 s expected from seed 1's 10 s) does not fit in 5 s,
    # so nothing runs, the earlier run is kept and the rest is listed
    here = jax.devices()[0].device_kind
    a = _tts_piece(tmp_path / "a.json", brax_seeds=[(1, [0.0, 30.0, 40.0])], card=here)
    out = tmp_path / "next"
    assert tts.main(["--tiny", "--evals", "3", "--brax-seeds", "1,2", "--variants", "none", "--max-seconds", "5",
                     "--resume", a, "--out", str(out)]) == 0
    assert "partial: not started within --max-seconds: Brax PPO seed 2" in capsys.readouterr().out
    assert json.loads((out / "time_to_score.json").read_text())["brax_ppo"]["seeds"] == [1]
    with pytest.raises(SystemExit):
        tts.main(["--tiny", "--max-seconds", "0", "--out", str(out)])


def test_time_to_score_pieces_merge(tmp_path):
    tts = importlib.import_module("benchmarks.time_to_score")
    # Brax PPO in one piece (seeds 1 and 2: final 40 and 60, so the score is 50), ppo_jax's two
    # seeds in another (40 then 55 for seed 0; 50 at its second evaluation for seed 1)
    a = _tts_piece(tmp_path / "a.json", brax_seeds=[(1, [0.0, 30.0, 40.0]), (2, [0.0, 50.0, 60.0])])
    b = _tts_piece(tmp_path / "b.json", ppo=[[[10.0, 20.0], [40.0, 50.0], [55.0, 45.0]]])
    out = tmp_path / "merged"
    assert tts.main(["--tiny", "--evals", "3", "--brax-seeds", "1,2", "--seeds", "2", "--variants",
                     "brax_like_all", "--resume", a, "--resume", b, "--out", str(out)]) == 0
    merged = json.loads((out / "time_to_score.json").read_text())
    assert merged["device_kind"] == "NVIDIA H200"  # nothing ran here, so the pieces' card
    brax = merged["brax_ppo"]
    assert brax["seeds"] == [1, 2] and brax["score"] == 50.0
    assert brax["time_to_score_s"] == {"per_run": [None, 2.0], "mean_of_runs": 3.0}  # mean curve 0, 40, 50
    row, = merged["ppo_jax"]
    assert row["time_to_score_s"] == {"per_seed": [8.0, 7.0], "mean_of_seeds": 8.0, "all_seeds": 8.0}
    assert row["steady_time_to_score_s"] == {"per_seed": [3.0, 2.0], "all_seeds": 3.0}
    md = (out / "time_to_score.md").read_text()
    assert "50.0 [-77.1, 177.1]" in md  # Brax's two runs, t(1) interval
    assert "| 8.0 / 8.0 | 3.0 | 2.67 |" in md  # the seeds' mean at 8 s, every seed by 8 s; 8 / 3 of Brax's
    assert tts.brax_settings("brax_ant", 2_000, 3, True, 1)[1] == 2880
    # refusals, before anything runs: another grid, another card, a bad seed list, a Brax run not
    # on ppo_jax's grid
    old_grid = _tts_piece(tmp_path / "d.json", brax_seeds=[(1, [0.0, 1.0, 2.0])], brax_steps=2000)
    for argv, says in ((["--tiny", "--resume", a], "ran env, steps, evals, tiny"),
                       (["--tiny", "--evals", "3", "--resume", old_grid], "not ppo_jax's evaluation grid"),
                       (["--tiny", "--evals", "3", "--resume", a, "--resume",
                         _tts_piece(tmp_path / "c.json", card="NVIDIA H100 80GB HBM3")], "different cards"),
                       (["--tiny", "--evals", "3", "--resume", a, "--brax-seeds", "1,2,3"], "this card is"),
                       (["--tiny", "--brax-seeds", "1,-2"], "each must be >= 0")):
        with pytest.raises(SystemExit, match=says):
            tts.main(argv + ["--out", str(tmp_path / "x")])


def test_time_to_score_evaluation_apart_plays_what_the_program_does():
    """`--evaluation apart` (the evaluation compiled on a thread as its own program; `apart_cb`
    with command buffers, which only a GPU uses) records the same evaluations at the same steps
    as the evaluation inside the training program."""
    tts = importlib.import_module("benchmarks.time_to_score")
    cfg = Config(env="pendulum", num_envs=4, num_steps=8, num_minibatches=2, num_epochs=2, total_env_steps=4 * 8 * 6,
                 hidden_sizes=(16, 16), eval_every=2, eval_envs=3, eval_steps=25)
    hp = HParams.make(norm_obs=1.0)
    inside, apart = tts.ppo_row(cfg, hp, 2), tts.ppo_row(cfg, hp, 2, evaluation="apart_cb")  # the CPU ignores CB
    assert inside["curve"]["steps"] == apart["curve"]["steps"] == [64, 128, 192]
    np.testing.assert_allclose(apart["curve"]["eval_return"], inside["curve"]["eval_return"], rtol=1e-6)
    assert len({tuple(r) for r in inside["curve"]["eval_return"]}) == 3  # the policy changed between evaluations
    assert "evaluation" not in inside and apart["evaluation"] == "apart_cb" and apart["evaluation_compiled_s"] > 0
    assert tts._name(apart) == "ppo_jax brax_config, evaluation apart_cb × 2"
