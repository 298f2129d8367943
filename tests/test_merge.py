"""experiments.merge: run folders of one sweep written as one (hand-made folders, no training)."""
import numpy as np
import pytest

from experiments import merge as merge_cli
from experiments.report import REQUIRED_METRICS, load_run_folder, write_run_folder


def _folder(path, env, seeds, iters=3, sweep="classic", partial=None, offset=0.0):
    runs = [{"run": i, "seed": s, "variant": "PPO (CleanRL settings)", "env": env} for i, s in enumerate(seeds)]
    shape = (len(runs), iters)
    metrics = {m: np.full(shape, 0.5) for m in REQUIRED_METRICS}
    metrics["env_steps"] = np.tile(np.arange(1, iters + 1) * 2048.0, (len(runs), 1))
    metrics["episode_return"] = offset + np.arange(np.prod(shape), dtype=float).reshape(shape)
    metrics["episodes"] = np.full(shape, 20.0)
    config = {"sweep": sweep, "preset": "paper", "runs": runs, "partial": partial,
              "command": f"python -m experiments.sweep {sweep} --env {env}", "date": "2026-12-16",
              "versions": {"mujoco-mjx": f"3.{len(seeds)}"}}
    return write_run_folder(path, config, runs, metrics, [])


def test_merge_concatenates_runs_and_writes_the_sweeps_table(tmp_path):
    a = _folder(tmp_path / "a", "hopper", [0, 1])
    b = _folder(tmp_path / "b", "walker2d", [0, 1, 2], offset=100.0)
    out = merge_cli.merge(tmp_path / "m", [a, b])
    rows = load_run_folder(out)["rows"]
    assert list(np.unique(rows["run"])) == [0, 1, 2, 3, 4]
    assert list(rows["env"][rows["run"] == 2]) == ["walker2d"] * 3  # b's first run is run 2
    src = load_run_folder(b)["rows"]
    np.testing.assert_array_equal(rows["episode_return"][rows["run"] >= 2], src["episode_return"])
    table = (out / "table_classic.csv").read_text().splitlines()
    assert [line.split(",")[:2] for line in table[1:]] == [["hopper", "2"], ["walker2d", "3"]]
    config = load_run_folder(out)["config"]
    assert [m["folder"] for m in config["merged_from"]] == [str(a), str(b)]
    assert [m["versions"]["mujoco-mjx"] for m in config["merged_from"]] == ["3.2", "3.3"]  # each folder's own
    assert (out / "fig_classic.png").stat().st_size > 0


def test_merge_refuses_what_would_mislead(tmp_path):
    a = _folder(tmp_path / "a", "hopper", [0, 1])
    with pytest.raises(ValueError, match="different sweeps"):
        merge_cli.merge(tmp_path / "m", [a, _folder(tmp_path / "o", "pendulum", [0], sweep="outer_lr")])
    with pytest.raises(ValueError, match="both hold env 'hopper'.*seed 1"):
        merge_cli.merge(tmp_path / "m", [a, _folder(tmp_path / "d", "hopper", [1, 2])])
    with pytest.raises(ValueError, match="different numbers of iterations"):
        merge_cli.merge(tmp_path / "m", [a, _folder(tmp_path / "i", "walker2d", [0], iters=4)])
    p = _folder(tmp_path / "p", "walker2d", [0], partial={"iterations": 2})
    with pytest.raises(ValueError, match="PARTIAL.*--allow-partial"):
        merge_cli.merge(tmp_path / "m", [a, p])
    out = merge_cli.merge(tmp_path / "m", [a, p], allow_partial=True)
    assert "includes PARTIAL" in (out / "summary.md").read_text()
    with pytest.raises(ValueError, match="at least two"):
        merge_cli.merge(tmp_path / "m2", [a])
    with pytest.raises(FileNotFoundError, match="not a run folder"):
        merge_cli.merge(tmp_path / "m2", [a, tmp_path / "nothing"])
    assert not (tmp_path / "m2").exists()


def test_merge_cli_reads_gzipped_metrics(tmp_path, capsys):
    import gzip
    import shutil
    a = _folder(tmp_path / "a", "hopper", [0])
    b = _folder(tmp_path / "b", "walker2d", [0])
    with open(b / "metrics.csv", "rb") as f, gzip.open(b / "metrics.csv.gz", "wb") as g:
        shutil.copyfileobj(f, g)
    (b / "metrics.csv").unlink()
    assert merge_cli.main([str(tmp_path / "m"), str(a), str(b)]) == 0
    assert "wrote" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        merge_cli.main([str(tmp_path / "m"), str(a), str(b)])  # exists: refused without --overwrite
    assert "exists" in capsys.readouterr().err
