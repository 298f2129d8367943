"""`python -m experiments.soccer_check` end to end at a toy size: the files it writes, and an
evaluation of the saved policy (`--evaluate-only`) equal to the one made right after training."""
import json

import jax
import numpy as np
import orbax.checkpoint as ocp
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

    # --resume trains on from train_state/ to a larger --env-steps: 16 more steps, one more
    # log line, and the optimizer state carried over (Adam's step count goes on from the first
    # piece's 1 iteration x 10 epochs x 4 minibatches instead of starting again at 0)
    soccer_check.main(["--resume", "--env-steps", "32", "--episodes", "2", "--out", str(out)])
    resumed = json.loads((out / "training.json").read_text())
    assert resumed["env_steps_trained"] == 32 and resumed["env_steps"] == 32
    assert resumed["training_log"][0] == training["training_log"][0] and len(resumed["training_log"]) == 2
    assert [p["env_steps_trained"] for p in resumed["pieces"]] == [16, 32]
    with ocp.StandardCheckpointer() as ckpt:  # read back by orbax alone, without a target tree
        kept = ckpt.restore((out / "train_state").absolute())
    counts = [int(leaf) for path, leaf in jax.tree_util.tree_flatten_with_path(kept["opt_state"])[0]
              if getattr(path[-1], "key", None) == "count"]
    assert counts and set(counts) == {80} and int(kept["iteration"]) == 2
    assert "env_state" not in kept
    assert json.loads((out / "result.json").read_text())["policies"]["trained"] != first["policies"]["trained"]
    assert resumed["pieces"][1]["resumed_from_env_steps"] == 16 and "warning" not in capsys.readouterr().out

    # a run cut off after train_state/ but before training.json: the state (at 32) is ahead of
    # the log (the first piece's, at 16); --resume says so and goes on from the state (here to
    # its own 32 steps, so nothing more is trained)
    (out / "training.json").write_text(json.dumps(training))
    soccer_check.main(["--resume", "--env-steps", "32", "--episodes", "2", "--out", str(out)])
    assert "train_state/ is at 32 env steps, training.json at 16" in capsys.readouterr().out
    cut = json.loads((out / "training.json").read_text())
    assert cut["env_steps_trained"] == 32 and len(cut["training_log"]) == 1
    assert [(p["env_steps_trained"], p.get("resumed_from_env_steps")) for p in cut["pieces"]] == [(16, None), (32, 32)]


def test_evaluate_only_and_resume_refuse_bad_input(tmp_path, capsys):
    with pytest.raises(SystemExit, match="training.json and policy/"):
        soccer_check.main(["--evaluate-only", "--out", str(tmp_path)])
    with pytest.raises(SystemExit, match="training.json and train_state/"):
        soccer_check.main(["--resume", "--out", str(tmp_path)])
    (tmp_path / "train_state").mkdir()  # a trained folder, as far as the check reads it
    (tmp_path / "training.json").write_text(json.dumps({"env_steps_trained": 32, "env_steps": 32}))
    with pytest.raises(SystemExit, match="--env-steps 16: .* has trained 32 already"):
        soccer_check.main(["--resume", "--env-steps", "16", "--out", str(tmp_path)])
    with pytest.raises(SystemExit):  # argparse's usage error, before anything is read
        soccer_check.main(["--resume", "--evaluate-only", "--out", str(tmp_path)])
    assert "--resume and --evaluate-only: choose one" in capsys.readouterr().err
