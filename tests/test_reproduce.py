"""`python -m experiments.reproduce`: a study moves forward call by call within each budget,
loses nothing between calls, and its merged folder holds the numbers of uninterrupted runs."""
import numpy as np
import pytest

from experiments import merge, reproduce, sweep
from experiments.report import load_run_folder



def _progress(root):
    return [p.progress()[0] for p in reproduce.pieces("smoke", root)]


def test_a_study_goes_piece_by_piece_to_the_uninterrupted_numbers(tmp_path, capsys, no_plots):
    root = tmp_path / "studies"
    # a budget shorter than any compile: each call makes one move (a chunk, at least)
    assert reproduce.main(["smoke", "--budget", "0.5", "--root", str(root)]) == 0
    first = _progress(root)
    assert 0 < first[0] and first[1] == 0  # the second piece waits for a later call
    seen = [first]
    for _ in range(6):
        if all(p.status() == "done" for p in reproduce.pieces("smoke", root)):
            break
        assert reproduce.main(["smoke", "--budget", "0.5", "--root", str(root)]) == 0
        seen.append(_progress(root))
        assert sum(seen[-1]) > sum(seen[-2])  # every call moves the study on
    assert len(seen) >= 3 and all(p.status() == "done" for p in reproduce.pieces("smoke", root))

    refs = []
    for env in ("cartpole", "acrobot"):
        refs.append(tmp_path / f"ref-{env}")
        assert sweep.main(["outer_lr", "--preset", "tiny", "--env", env, "--progress", "2", "--out", str(refs[-1])]) == 0
    merge.merge(tmp_path / "ref", refs)
    got, want = load_run_folder(root / "smoke" / "merged")["rows"], load_run_folder(tmp_path / "ref")["rows"]
    assert set(got) == set(want)
    for name in want:
        np.testing.assert_array_equal(got[name], want[name], err_msg=name)

    capsys.readouterr()
    assert reproduce.main(["smoke", "--status", "--root", str(root)]) == 0
    out = capsys.readouterr().out
    assert "2 of 2 pieces done" in out and str(root / "smoke" / "merged") in out
    assert [line.split()[:2] for line in out.splitlines()[1:]] == [["cartpole", "done"], ["acrobot", "done"]]
    assert all(line.endswith("8/8 iterations") for line in out.splitlines()[1:])


def test_tasks_runs_only_those_pieces_and_merges_what_is_done(tmp_path, capsys, no_plots):
    root = tmp_path / "studies"
    assert reproduce.main(["smoke", "--budget", "600", "--tasks", "acrobot", "--root", str(root)]) == 0
    cartpole, acrobot = reproduce.pieces("smoke", root)
    assert (cartpole.status(), acrobot.status()) == ("not started", "done")
    assert load_run_folder(root / "smoke" / "merged")["config"]["envs"] == ["acrobot"]


def test_status_of_a_study_not_started(tmp_path, capsys):
    assert reproduce.main(["smoke", "--status", "--root", str(tmp_path)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("smoke (outer_lr --preset tiny): 0 of 2 pieces done; merged: not yet")
    assert out[1].split() == ["cartpole", "not", "started", "0/8", "iterations"]
    assert not (tmp_path / "smoke").exists()


@pytest.mark.parametrize("argv, message", [
    (["nope", "--budget", "5"], "unknown study 'nope'; known studies: early_stop, heavy_tails"),
    (["smoke", "--budget", "0"], "--budget 0: give seconds > 0"),
    (["smoke", "--budget", "-3"], "--budget -3: give seconds > 0"),
    (["smoke", "--budget", "nan"], "--budget nan: give seconds > 0"),
    (["smoke"], "give --budget SECONDS (or --status)"),
    (["smoke", "--budget", "5", "--tasks", "acrobot,hopper"],
     "--tasks acrobot,hopper: hopper not a task of smoke; its tasks: cartpole, acrobot"),
])
def test_bad_name_or_budget_is_one_line(tmp_path, capsys, argv, message):
    assert reproduce.main([*argv, "--root", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {message}") and err.count("\n") == 1
    assert not (tmp_path / "smoke").exists()


def test_adopt_takes_a_finished_piece_from_elsewhere(tmp_path, capsys, no_plots):
    """A finished piece copied out without its state (as a results folder is committed) is the
    piece of its task in another root; what is not that piece is refused in one line."""
    import json
    import shutil

    done = tmp_path / "elsewhere"
    assert reproduce.main(["smoke", "--budget", "600", "--tasks", "acrobot", "--root", str(done)]) == 0
    committed = tmp_path / "results" / "acrobot"
    shutil.copytree(done / "smoke" / "pieces" / "acrobot", committed, ignore=shutil.ignore_patterns("state"))
    root = tmp_path / "fresh"
    capsys.readouterr()
    assert reproduce.main(["smoke", "--status", "--adopt", str(committed), "--root", str(root)]) == 0
    assert f"adopt: {committed} is smoke's acrobot piece (done)" in capsys.readouterr().out
    cartpole, acrobot = reproduce.pieces("smoke", root)
    assert (cartpole.status(), acrobot.status()) == ("not started", "done") and not (acrobot.folder / "state").exists()
    assert reproduce.main(["smoke", "--status", "--adopt", str(committed), "--root", str(root)]) == 0
    assert "piece is done already" in capsys.readouterr().out
    # merged with nothing left to run: the adopted piece's numbers, as the original's
    assert reproduce.main(["smoke", "--budget", "600", "--tasks", "acrobot", "--root", str(root)]) == 0
    got, want = load_run_folder(root / "smoke" / "merged")["rows"], load_run_folder(done / "smoke" / "merged")["rows"]
    assert set(got) == set(want)
    for k in want:
        np.testing.assert_array_equal(got[k], want[k], err_msg=k)  # NaN where no episode ended, on both

    config = json.loads((committed / "config.json").read_text())
    bad = {"no_config": None, "other_sweep": {**config, "sweep": "classic"},
           "partial": {**config, "complete": False}, "other_seeds": {**config, "runs": config["runs"][:1]},
           "two_tasks": {**config, "envs": ["acrobot", "cartpole"]}}
    messages = {"no_config": "not a run folder (no config.json)",
                "other_sweep": "a run of classic --preset tiny, not smoke's outer_lr --preset tiny",
                "partial": "PARTIAL; only a finished piece can be adopted",
                "other_seeds": "its 1 runs are not the", "two_tasks": "runs acrobot, cartpole; a piece is one of"}
    for name, cfg in bad.items():
        folder = tmp_path / "bad" / name
        folder.mkdir(parents=True)
        if cfg is not None:
            (folder / "config.json").write_text(json.dumps(cfg))
        assert reproduce.main(["smoke", "--status", "--adopt", str(folder), "--root", str(tmp_path / name)]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"error: --adopt {folder}: {messages[name]}") and err.count("\n") == 1, err
        assert not (tmp_path / name / "smoke" / "pieces" / "acrobot").exists()
