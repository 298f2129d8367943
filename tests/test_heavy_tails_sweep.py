"""The heavy_tails sweep: its variants at the paper's Table 1, its report on hand-made metrics
(stage selection, the gap closed), and the tiny preset end to end."""
import json

import numpy as np
import pytest

from experiments import plan, plots, sweep
from experiments.sweeps import heavy_tails as ht

FIGURES = ("fig2_on_policy_kurtosis.png", "fig3_off_policy_kurtosis.png", "fig5_returns.png",
           "fig8_advantage_kurtosis.png", "fig11_on_policy_alpha.png", "fig12_on_policy_gaussian.png",
           "fig18_adv_clip_returns.png")


def _hp(p, label):
    i = next(i for i, r in enumerate(p.runs) if r["variant"] == label)
    return p.hparams[i].to_json()


def test_variants_are_table_1():
    p = plan.plan("heavy_tails", preset="paper")
    assert p.envs == ("hopper", "walker2d", "halfcheetah", "ant", "humanoid", "swimmer", "inverted_pendulum",
                      "reacher") and p.seeds == 8
    ppo, noclip, robust, a2c = (_hp(p, v) for v in (ht.PPO, ht.NOCLIP, ht.ROBUST, ht.A2C))
    for hp in (ppo, noclip, robust):
        assert hp["gamma"] == pytest.approx(0.99) and hp["gae_lambda"] == pytest.approx(0.95)
        assert hp["ent_coef"] == 0 and hp["vf_coef"] == 2.0 and hp["adv_clip"] is None
    assert ppo["lr"] == pytest.approx(3e-4) and ppo["lr_critic"] == pytest.approx(3e-4)
    assert (ppo["clip_surrogate"], ppo["clip_eps"], ppo["clip_grad"], ppo["max_grad_norm"], ppo["gmom"]) == \
        (1, pytest.approx(0.2), 1, 0.5, 0)
    for hp in (noclip, robust):
        assert hp["lr"] == pytest.approx(8e-5) and hp["lr_critic"] == pytest.approx(8e-5)
        assert hp["clip_surrogate"] == hp["clip_value"] == hp["clip_grad"] == 0
    assert noclip["gmom"] == 0 and robust["gmom"] == 1
    assert a2c["epochs"] == 1 and a2c["clip_surrogate"] == 0
    clip = _hp(p, ht.adv_clip_label(ht.ADV_CLIP))
    assert clip == ppo | {"adv_clip": ht.ADV_CLIP}
    configs = {key: c for (e, key), c in p.configs.items() if e == "hopper"}
    main, a2c_config = configs[()], configs[tuple(ht.A2C_CONFIG.items())]
    robust_config = configs[tuple(ht.ROBUST_CONFIG.items())]
    assert (main.num_envs, main.num_steps, main.num_minibatches, main.num_epochs) == (64, 32, 32, 10)
    assert (main.gmom_blocks, main.gmom_iterations, main.tail_every, main.robust_grads) == (8, 100, 10, False)
    assert robust_config == main.replace(robust_grads=True)  # only ROBUST-PPO-NOCLIP pays for per-sample gradients
    robust_runs = {p.runs[i]["variant"] for i in p.programs[tuple(ht.ROBUST_CONFIG.items())]}
    assert robust_runs == {ht.ROBUST} and ht.ROBUST not in {p.runs[i]["variant"] for i in p.programs[()]}
    assert a2c_config.num_minibatches == 1 and a2c_config.batch_size == main.batch_size
    assert a2c_config.num_iterations == main.num_iterations == 488


def test_grid_is_table_1_sweep():
    labels = [v.label for v in ht.variants(True)]
    assert len(labels) == len(set(labels)) == 3 * 8 * 5 + len(ht.ADV_CLIPS) + 1
    assert {ht.PPO, ht.NOCLIP, ht.ROBUST, ht.A2C} <= set(labels)
    lrs = {v.hparams["lr"] for v in ht.variants(True) if v.label.startswith("ROBUST")}
    assert lrs == set(ht.PAPER_LRS)


def test_stages_by_hand():
    nan = np.nan
    returns = np.array([[-10, nan, -8, -4, -6, 0, 0, 0],     # init −10, max 0: 50% at −5, 75% at −2.5
                        [1, 1, 1, 1, 1, 1, 1, 1],             # flat: reached at once
                        [nan, nan, 0, 2, 4, 6, 8, 10]], float)  # reaches 5 at col 5, 7.5 at col 6
    logged = np.zeros((3, 8), bool)
    logged[:, ::2] = True  # columns 0, 2, 4, 6
    stages = ht.stage_columns(returns, logged)
    # run 0: −4 at col 3 is not logged; col 4 (−6) is below −5; first logged at/above −5 is col 6
    np.testing.assert_array_equal(stages, [[0, 6, 6], [0, 0, 0], [0, 6, 6]])
    assert (ht.stage_columns(returns, np.zeros((3, 8), bool)) == -1).all()


def test_epoch_profile_picks_the_column():
    metrics = {"tail_actor_kurtosis": np.array([[1.0, 2.0], [3.0, 4.0]]),
               "tail_actor_kurtosis_e2": np.array([[21.0, 22.0], [23.0, 24.0]]),
               "tail_actor_kurtosis_e1": np.array([[11.0, 12.0], [13.0, 14.0]])}
    prof = ht.epoch_profile(metrics, "actor_kurtosis", np.array([1, -1]))
    np.testing.assert_array_equal(prof[0], [2.0, 12.0, 22.0])
    assert np.isnan(prof[1]).all()


def test_gap_closed_by_hand():
    point, low, high = ht.gap_closed([10.0, 12.0, 11.0], [0.0, 2.0, 1.0], [5.0, 7.0, 6.0, np.nan])
    assert point == pytest.approx((6 - 1) / (11 - 1))
    assert low < 0.5 < high and -1 < low and high < 2
    assert np.isnan(ht.gap_closed([1.0], [0.0], [0.5])[1])
    assert ht.gap_closed([1.0], [0.0], [0.5])[0] == pytest.approx(0.5)
    assert np.isnan(ht.gap_closed([], [0.0], [1.0])[0])


def _synthetic(seeds=3, n_iter=20, epochs=4):
    labels = [ht.PPO, ht.NOCLIP, ht.ROBUST, ht.adv_clip_label(3.0), ht.A2C]
    finals = {ht.PPO: 100.0, ht.NOCLIP: 0.0, ht.ROBUST: 80.0, ht.adv_clip_label(3.0): 90.0, ht.A2C: 10.0}
    rng = np.random.default_rng(0)
    runs, rows = [], []
    for v in labels:
        for s in range(seeds):
            runs.append({"run": len(runs), "seed": s, "variant": v, "env": "pendulum"})
            rows.append(finals[v] * np.linspace(0, 1, n_iter) + rng.normal(0, 1, n_iter))
    R = len(runs)
    ret = np.array(rows)
    every = np.arange(n_iter) % 5 == 0
    tail = lambda base: np.where(every, base + rng.uniform(0, 1, (R, n_iter)), np.nan)
    m = {"env_steps": np.tile(2048.0 * np.arange(1, n_iter + 1), (R, 1)), "episode_return": ret,
         "episodes": np.full((R, n_iter), 10.0)}
    m |= {k: rng.normal(size=(R, n_iter)) for k in ("policy_loss", "value_loss", "approx_kl_k3", "entropy")}
    for net in ("actor", "critic", "ratio"):
        for stat in ("kurtosis", "alpha", "gaussian"):
            if net == "ratio" and stat != "kurtosis":
                continue
            m[f"tail_{net}_{stat}"] = tail(np.full((R, n_iter), 3.0))
            m |= {f"tail_{net}_{stat}_e{k}": tail(np.full((R, n_iter), 3.0 + k)) for k in range(1, epochs)}
    m |= {f"tail_{k}_kurtosis": tail(np.full((R, n_iter), 3.0)) for k in ("adv_pos", "adv_neg", "reward", "value")}
    return runs, m


def test_report_on_synthetic_metrics(tmp_path):
    runs, metrics = _synthetic()
    md = ht.report(tmp_path, runs, metrics)
    for name in FIGURES:
        assert (tmp_path / name).stat().st_size > 1000, name
    gap = (tmp_path / "table_gap_closed.csv").read_text().splitlines()
    _, point, low, high = gap[1].split(",")
    assert 0.6 < float(point) < 1.0 and float(low) < float(point) < float(high)
    assert "| pendulum |" in md and "ROBUST-PPO-NOCLIP" in md
    # every off-policy epoch adds 1 to the kurtosis: κ^(1/4) rises from epoch 0 to epoch 3
    off = [line for line in md.splitlines() if "off-policy actor" in line and "initialization" in line]
    assert off and all("(n=3)" in line and "| —" not in line for line in off)
    stages = (tmp_path / "table_stages.csv").read_text().splitlines()
    assert stages[0] == "run,env,variant,seed,iteration_initialization,iteration_50%,iteration_75%"
    # a linear rise with noise: 50% of the way is near the middle, on a logged iteration (every 5th)
    ppo = [line.split(",") for line in stages[1:4]]
    assert all(r[4] == "0" and int(r[5]) in (10, 15) and int(r[6]) == 15 for r in ppo)


@pytest.mark.slow
def test_tiny_preset_end_to_end(tmp_path, monkeypatch):
    monkeypatch.setattr(plots, "write_plots", lambda *a, **k: None)  # every sweep's plot_*.png: not read here
    out = tmp_path / "run"
    assert sweep.main(["heavy_tails", "--preset", "tiny", "--out", str(out), "--progress", "1"]) == 0
    for name in FIGURES + ("summary.md", "metrics.csv", "table_final_returns.csv", "table_stages.csv"):
        assert (out / name).is_file(), name
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["configs"]["pendulum"]["tail_every"] == 1
    summary = (out / "summary.md").read_text()
    assert "## Final returns and the gap closed" in summary and "on-policy actor κ^(1/4)" in summary
