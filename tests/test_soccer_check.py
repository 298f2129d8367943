"""`python -m experiments.soccer_check` end to end at a toy size: the files it writes, and an
evaluation of the saved policy (`--evaluate-only`) equal to the one made right after training."""
import json

import numpy as np
import pytest

from experiments import soccer_check

TINY = ["--num-envs", "4", "--num-steps", "4", "--env-steps", "16", "--episodes", "2", "--chunk", "1"]


# at this size no episode ends within a chunk: its log line is NaN, with no numpy warning
@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_train_then_evaluate_the_saved_policy(tmp_path, capsys):
    out = tmp_path / "soccer"
    soccer_check.main([*TINY, "--out", str(out)])
    first = json.loads((out / "result.json").read_text())
    training = json.loads((out / "training.json").read_text())
    assert first["env"] == "soccer_walker2d" and first["env_steps_trained"] == 16 == training["env_steps_trained"]
    assert training["config"]["num_envs"] == 4 and "num_envs" not in training  # sizes kept once, in config
    assert len(first["training_log"]) == 1 and (out / "policy").is_dir() and (out / "result.md").is_file()
    assert set(first["policies"]) == {"trained", "random", "untrained"}
    for stats in first["policies"].values():
        assert 1 <= stats["length"]["mean"] <= 500 and np.isfinite(stats["ball_progress"]["mean"])
    assert first["versions"]["mujoco-mjx"] and not first["evaluation"]["from_saved_policy"]

    # the env and sizes come from training.json, not from the flags (TINY's are not passed)
    soccer_check.main(["--evaluate-only", "--episodes", "2", "--out", str(out)])
    again = json.loads((out / "result.json").read_text())
    assert again["evaluation"]["from_saved_policy"] and again["training_log"] == first["training_log"]
    assert again["policies"] == first["policies"]  # same policy, same starts, same device
    assert "evaluated on" not in (out / "result.md").read_text()  # same machine: said once


def test_evaluate_only_needs_a_trained_folder(tmp_path):
    with pytest.raises(SystemExit, match="training.json and policy/"):
        soccer_check.main(["--evaluate-only", "--out", str(tmp_path)])
