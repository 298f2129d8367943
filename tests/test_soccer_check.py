"""`python -m experiments.soccer_check` end to end at a toy size: the files it writes, an
evaluation of the saved policy (`--evaluate-only`) equal to the one made right after training,
`--resume` (after a run killed mid-training, and after one cut off between two of its writes);
and, without compiling, what each mode reads from training.json, what train_state/ carries
over, and how a save cut off between its two renames is mended."""
import json
import os
import pathlib
import types

import jax
import numpy as np
import orbax.checkpoint as ocp
import pytest

from experiments import soccer_check
from ppo_jax import checkpoint

# a training.json as _resolve reads it: 8 envs x 2 steps, 32 of 64 env steps trained
RUN = {"env": "soccer_humanoid", "seed": 3, "env_steps": 64, "env_steps_trained": 32,
       "config": {"num_envs": 8, "num_steps": 2}}
TINY = ["--num-envs", "4", "--num-steps", "4", "--env-steps", "32", "--episodes", "2", "--chunk", "1"]


class _Killed(Exception):
    pass


def _killed_at_second_call(fn):
    calls = []

    def wrapped(*args, **kwargs):
        calls.append(None)
        if len(calls) == 2:
            raise _Killed
        return fn(*args, **kwargs)
    return wrapped


# at this size no episode ends within a chunk: its log line is NaN, with no numpy warning
@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_train_then_evaluate_the_saved_policy(tmp_path, capsys, monkeypatch):
    # one training program in all (compiled once, then loaded from the session's compile
    # cache): the first run is stopped by --train-seconds 0 before its first chunk, so that
    # --resume trains on with the same Config (32 steps; a larger --env-steps would be another
    # program, checked without compiling below)
    out = tmp_path / "soccer"
    soccer_check.main([*TINY, "--train-seconds", "0", "--out", str(out)])
    first = json.loads((out / "result.json").read_text())
    training = json.loads((out / "training.json").read_text())
    assert first["env"] == "soccer_walker2d" and first["env_steps_trained"] == 0 == training["env_steps_trained"]
    assert training["env_steps"] == 32 and first["training_log"] == [] and training["pieces"][0]["env_steps_trained"] == 0
    assert training["config"]["num_envs"] == 4 and "num_envs" not in training  # sizes kept once, in config
    assert (out / "policy").is_dir() and (out / "result.md").is_file()
    assert set(first["policies"]) == {"trained", "random", "untrained"}
    for stats in first["policies"].values():
        assert 1 <= stats["length"]["mean"] <= 500 and np.isfinite(stats["ball_progress"]["mean"])
    assert first["policies"]["trained"] == first["policies"]["untrained"]  # nothing trained: the same policy
    assert first["versions"]["mujoco-mjx"] and not first["evaluation"]["from_saved_policy"]

    # the env and sizes come from training.json, not from the flags (TINY's are not passed)
    soccer_check.main(["--evaluate-only", "--episodes", "2", "--out", str(out)])
    again = json.loads((out / "result.json").read_text())
    assert again["evaluation"]["from_saved_policy"] and again["training_log"] == first["training_log"]
    assert again["policies"] == first["policies"]  # same policy, same starts, same device
    assert "evaluated on" not in (out / "result.md").read_text()  # same machine: said once

    # --resume trains on from train_state/, writing it after every chunk (--save-every 0); killed
    # during its second chunk (here: as it begins that chunk's write), the run keeps the first
    with monkeypatch.context() as patch:
        patch.setattr(soccer_check, "_write_progress", _killed_at_second_call(soccer_check._write_progress))
        with pytest.raises(_Killed):
            soccer_check.main(["--resume", "--episodes", "2", "--chunk", "1", "--save-every", "0", "--out", str(out)])
    killed = json.loads((out / "training.json").read_text())
    assert killed["env_steps_trained"] == 16 and [m["env_steps"] for m in killed["training_log"]] == [16]
    assert [(p["env_steps_trained"], p.get("resumed_from_env_steps")) for p in killed["pieces"]] == [(0, None), (16, 0)]
    assert int(checkpoint.read(out / "train_state")["iteration"]) == 1

    # and the next --resume goes on from it to the run's --env-steps: one chunk, one more log line
    soccer_check.main(["--resume", "--episodes", "2", "--chunk", "1", "--out", str(out)])
    resumed = json.loads((out / "training.json").read_text())
    assert resumed["env_steps_trained"] == 32 and resumed["env_steps"] == 32
    assert [m["env_steps"] for m in resumed["training_log"]] == [16, 32]
    assert [(p["env_steps_trained"], p.get("resumed_from_env_steps")) for p in resumed["pieces"]] == [
        (0, None), (16, 0), (32, 16)]
    with ocp.StandardCheckpointer() as ckpt:  # read back by orbax alone, without a target tree
        kept = ckpt.restore((out / "train_state").absolute())
    counts = [int(leaf) for path, leaf in jax.tree_util.tree_flatten_with_path(kept["opt_state"])[0]
              if getattr(path[-1], "key", None) == "count"]
    # Adam's steps: 2 iterations x 10 epochs x 4 minibatches, over the two pieces
    assert counts and set(counts) == {80} and int(kept["iteration"]) == 2
    assert "env_state" not in kept
    trained = json.loads((out / "result.json").read_text())["policies"]["trained"]
    assert trained != first["policies"]["trained"] and "warning" not in capsys.readouterr().out

    # a run cut off after train_state/ but before training.json: the state (at 32) is ahead of
    # the log (the first piece's, at 0); --resume says so and goes on from the state, here to
    # its own 32 steps, so that nothing is trained (a resume from anything but the saved state
    # would train 32 steps and log them)
    (out / "training.json").write_text(json.dumps(training))
    soccer_check.main(["--resume", "--env-steps", "32", "--episodes", "2", "--out", str(out)])
    assert "train_state/ is at 32 env steps, training.json at 0" in capsys.readouterr().out
    cut = json.loads((out / "training.json").read_text())
    assert cut["env_steps_trained"] == 32 and cut["training_log"] == []
    assert [(p["env_steps_trained"], p.get("resumed_from_env_steps")) for p in cut["pieces"]] == [(0, None), (32, 32)]
    assert json.loads((out / "result.json").read_text())["policies"]["trained"] == trained  # the state at 32


def test_evaluate_only_and_resume_refuse_bad_input(tmp_path, capsys):
    with pytest.raises(SystemExit, match="training.json and policy/"):
        soccer_check.main(["--evaluate-only", "--out", str(tmp_path)])
    with pytest.raises(SystemExit, match="training.json and train_state/"):
        soccer_check.main(["--resume", "--out", str(tmp_path)])
    (tmp_path / "train_state").mkdir()  # not a checkpoint
    (tmp_path / "training.json").write_text(json.dumps(RUN))
    with pytest.raises(SystemExit, match="train_state cannot be read"):
        soccer_check.main(["--resume", "--out", str(tmp_path)])
    (tmp_path / "train_state").rmdir()
    checkpoint.save(tmp_path / "train_state", {"iteration": np.int32(3)})  # 3 x 16 steps, ahead of the log's 32
    with pytest.raises(SystemExit, match="--env-steps 40: .* has trained 48 already"):
        soccer_check.main(["--resume", "--env-steps", "40", "--out", str(tmp_path)])
    with pytest.raises(SystemExit):  # argparse's usage error, before anything is read
        soccer_check.main(["--resume", "--evaluate-only", "--out", str(tmp_path)])
    assert "--resume and --evaluate-only: choose one" in capsys.readouterr().err
    for flag, value in (("--episodes", "1"), ("--chunk", "0"), ("--train-seconds", "-1"), ("--save-every", "-5")):
        with pytest.raises(SystemExit):
            soccer_check.main([flag, value, "--out", str(tmp_path)])
        shown = float(value) if flag in ("--train-seconds", "--save-every") else value
        assert f"{flag} {shown}: must be at least" in capsys.readouterr().err


def test_resume_and_evaluate_only_take_the_run_from_training_json(tmp_path, capsys):
    """The flags each mode ends up with, read from a run's training.json (nothing compiled)."""
    checkpoint.save(tmp_path / "train_state", {"iteration": np.int32(2)})  # 2 x 16 steps, as logged
    (tmp_path / "policy").mkdir()
    (tmp_path / "training.json").write_text(json.dumps(RUN))
    for flags, env_steps in ((["--resume"], 64), (["--resume", "--env-steps", "128"], 128),
                             (["--evaluate-only", "--env-steps", "128"], 64)):
        args = soccer_check._parse([*flags, "--num-envs", "99", "--seed", "7", "--out", str(tmp_path)])
        out, training = soccer_check._resolve(args)
        assert out == tmp_path and training == RUN
        assert (args.env, args.seed, args.num_envs, args.num_steps, args.env_steps) == ("soccer_humanoid", 3, 8, 2, env_steps)
    assert "resuming at 32 env steps" in capsys.readouterr().out
    args = soccer_check._parse(["--out", str(tmp_path)])  # a new run: its own flags and the default steps
    assert soccer_check._resolve(args) == (tmp_path, None) and args.env_steps == 98_304 and args.num_envs == 32


def test_train_state_round_trip_carries_the_optimizer_state(tmp_path, tiny_trainer, tiny_default,
                                                             assert_trees_equal):
    """What --resume reads back of a trained state (here TINY's cartpole after 4 iterations) into
    a fresh one: every field it keeps, Adam's step counts included; the env states stay fresh."""
    hp, trained, _ = tiny_default
    soccer_check._save(tmp_path, "train_state", trained, soccer_check.RESUME_FIELDS)
    fresh = jax.jit(tiny_trainer.init)(jax.random.key(1), hp)
    back = soccer_check._load(tmp_path / "train_state", fresh, soccer_check.RESUME_FIELDS)
    for field in soccer_check.RESUME_FIELDS:
        assert_trees_equal(getattr(back, field), getattr(trained, field))
    assert_trees_equal(back.env_state, fresh.env_state)
    assert int(back.iteration) == 4 and not list(tmp_path.glob("*.tmp-*"))


def test_a_save_cut_off_between_its_renames_is_put_back(tmp_path, capsys, monkeypatch):
    """A kill after _save moved the old folder aside and before the new one took its place: the
    new folder, written whole, is put back (as the next save or _resolve does first); where the
    new one is unfinished, the old one is."""
    def state(value):
        return types.SimpleNamespace(x=np.full(3, value, np.float32))

    def stored():
        return checkpoint.read(tmp_path / "policy")["x"].tolist()

    def killed_before_the_new_one_is_in_place(src, dst):
        # The process dies here: nothing after it runs, the restore in replace_folder included.
        if dead or (pathlib.Path(src).name.startswith("policy.tmp-")
                    and pathlib.Path(dst).name == "policy"):
            dead.append(src)
            raise _Killed
        return replace(src, dst)

    soccer_check._save(tmp_path, "policy", state(1), ("x",))
    replace, dead = os.replace, []
    with monkeypatch.context() as patch:
        patch.setattr(os, "replace", killed_before_the_new_one_is_in_place)
        with pytest.raises(_Killed):
            soccer_check._save(tmp_path, "policy", state(2), ("x",))
    assert not (tmp_path / "policy").exists() and len(list(tmp_path.glob("policy.old-*"))) == 1
    soccer_check._recover(tmp_path, "policy")
    assert "put back from policy.tmp-" in capsys.readouterr().out and stored() == [2, 2, 2]
    soccer_check._save(tmp_path, "policy", state(3), ("x",))  # and the next save clears the old one
    assert stored() == [3, 3, 3] and [p.name for p in tmp_path.iterdir()] == ["policy"]

    (tmp_path / "policy").rename(tmp_path / "policy.old-7")  # and the new one unfinished:
    (tmp_path / "policy.tmp-8.orbax-checkpoint-tmp-0").mkdir()
    (tmp_path / "training.json").write_text(json.dumps(RUN))
    assert soccer_check._resolve(soccer_check._parse(["--evaluate-only", "--out", str(tmp_path)]))[1] == RUN
    assert "put back from policy.old-7" in capsys.readouterr().out and stored() == [3, 3, 3]
