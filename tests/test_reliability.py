"""No lost work, no late errors: periodic checkpoints that --resume continues, stale pieces
removed, every bad output or input refused by name before compiling, strict JSON, divergence
on any metric that must be finite."""
import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from experiments import preflight, stats, sweep

ROOT = Path(__file__).parent.parent
TINY = ["outer_lr", "--preset", "tiny"]


@pytest.fixture
def no_compile(monkeypatch):
    import jax

    def refuse(*a, **k):
        raise AssertionError("compiled despite bad input")

    monkeypatch.setattr(jax, "jit", refuse)



def _refused(argv, capsys) -> str:
    assert sweep.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    return err


@pytest.mark.parametrize("argv, message", [
    (["--set", "lr=abc"], "--set lr=abc: lr must be a number"),
    (["--set", "lr=inf"], "--set lr=inf: lr must be a finite number"),
    (["--set", "lr=nan"], "--set lr=nan: lr must be a finite number"),
    (["--config", "num_envs=inf"], "--config num_envs=inf: num_envs must be a finite number"),
    (["--env", ""], "--env '': give a task name"),
    (["--env", "minatar_breakout"], "minatar_breakout needs gymnax: pip install gymnax"),
    (["--save-every", "10"], "--save-every 10: it saves the state, so it needs --save-state"),
    (["--save-state", "--save-every", "-1"], "--save-every -1: give seconds >= 0"),
])
def test_bad_input_is_named_before_compiling(argv, message, capsys, no_compile):
    if "minatar_breakout" in argv and importlib.util.find_spec("gymnax"):
        pytest.skip("gymnax is installed")
    assert message in _refused(TINY + argv, capsys)


def test_epochs_inf_stays_allowed_and_is_written_as_null():
    from experiments.plan import parse_overrides

    assert parse_overrides(["epochs=inf"], "set") == {"epochs": float("inf")}


def test_unknown_env_and_list_mark_tasks_that_need_a_package(capsys, no_compile):
    assert "minatar_breakout (needs gymnax" in _refused(TINY + ["--env", "nope"], capsys)
    assert sweep.main(["--list"]) == 0
    assert "minatar_breakout (needs gymnax" in capsys.readouterr().out


def test_outputs_that_cannot_be_written_are_refused_before_compiling(tmp_path, capsys, no_compile):
    a_file = tmp_path / "file"
    a_file.write_text("x")
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        assert "that is a file" in _refused(TINY + ["--out", str(a_file), "--overwrite"], capsys)
        assert "is a file, so no folder" in _refused(TINY + ["--out", str(a_file / "run")], capsys)
        assert "cannot write in /proc" in _refused(TINY + ["--out", "/proc/x"], capsys)
        if not os.access(locked, os.W_OK):  # root may write anywhere
            assert "cannot write in" in _refused(TINY + ["--out", str(locked / "run")], capsys)
    finally:
        locked.chmod(0o700)


def test_a_sweep_that_does_not_fit_in_memory_is_refused_at_once(capsys, monkeypatch):
    """The per-run estimate is from jax.eval_shape; nothing compiles, nothing trains."""
    import jax

    t0 = time.perf_counter()
    monkeypatch.setattr(jax, "jit", lambda *a, **k: (_ for _ in ()).throw(AssertionError("compiled")))
    err = _refused(TINY + ["--seeds", "100000", "--out", "/tmp/never-written"], capsys)
    assert "300000 runs need about" in err and "lower --seeds" in err
    assert time.perf_counter() - t0 < 120


def test_disk_too_small_for_the_state_is_refused(tmp_path, capsys, monkeypatch, no_compile):
    import shutil

    monkeypatch.setattr(shutil, "disk_usage", lambda p: shutil._ntuple_diskusage(10**9, 10**9, 100))
    err = _refused(TINY + ["--out", str(tmp_path / "run"), "--save-state"], capsys)
    assert "the saved state needs about" in err and "100 B is free" in err


def test_resume_names_a_cut_off_config_or_state(tmp_path, capsys, no_compile):
    folder = tmp_path / "cut"
    (folder / "state" / "cartpole-0").mkdir(parents=True)
    (folder / "config.json").write_text('{"argv": ["outer_lr"], "complete": false, "sweep": "outer_')
    assert f"{folder}/config.json: not valid JSON" in _refused(["--resume", str(folder)], capsys)
    (folder / "config.json").write_text("")
    assert f"{folder}/config.json: the file is empty" in _refused(["--resume", str(folder)], capsys)
    (folder / "config.json").write_text(json.dumps({"argv": TINY, "complete": False}))
    np.savez(folder / "state" / "cartpole-0.npz", env_steps=np.zeros((2, 3)))
    data = (folder / "state" / "cartpole-0.npz").read_bytes()
    (folder / "state" / "cartpole-0.npz").write_bytes(data[: len(data) // 2])
    err = _refused(["--resume", str(folder)], capsys)
    assert "cartpole-0.npz: cut off or corrupt" in err


def test_stale_pieces_of_killed_runs_are_removed_by_the_next_run(tmp_path, capsys, no_compile):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    out = tmp_path / "run"
    stale = tmp_path / f"run.partial-{dead.pid}"
    (stale / "state" / "cartpole-0-tmp").mkdir(parents=True)
    live = tmp_path / f"run.partial-{os.getppid()}"
    live.mkdir()
    _refused(TINY + ["--out", str(out), "--set", "lr=abc"], capsys)  # the plan is refused first
    assert stale.exists()
    assert sweep.main(TINY + ["--out", str(out), "--seeds", "100000"]) == 2
    assert not stale.exists() and live.exists()
    assert f"removed 1 piece(s) left by killed runs: {stale.name}" in capsys.readouterr().out


def test_a_kill_between_two_renames_moves_the_old_folder_back(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    old = tmp_path / f"run.old-{dead.pid}"
    old.mkdir()
    (old / "config.json").write_text("{}")
    lines = []
    preflight.remove_stale(tmp_path / "run", log=lines.append)
    assert (tmp_path / "run" / "config.json").is_file() and not old.exists() and len(lines) == 1


def test_divergence_is_any_metric_that_must_be_finite():
    """outer_update_norm infinite is divergence; NaN returns (no episode ended) and tail_*
    diagnostics off their schedule are not."""
    m = {"env_steps": np.ones((3, 4)), "episode_return": np.full((3, 4), np.nan),
         "tail_alpha": np.full((3, 4), np.nan), "policy_loss": np.zeros((3, 4)),
         "outer_update_norm": np.zeros((3, 4))}
    m["outer_update_norm"][1, 2:] = np.inf
    m["policy_loss"][2, 3] = np.nan
    diverged, first = stats.divergence(m)
    assert diverged.tolist() == [False, True, True] and first.tolist() == [-1, 2, 3]
    assert stats.diverged_metrics(m, 1) == ["outer_update_norm"] and stats.diverged_metrics(m, 0) == []


def _strict(text: str):
    def refuse(name):
        raise ValueError(f"non-standard JSON constant {name}")
    return json.loads(text, parse_constant=refuse)


@pytest.mark.slow
def test_every_json_a_sweep_writes_is_strict_and_the_kill_resumes_to_the_same_numbers(tmp_path, no_plots):
    """SIGKILL of a sweep's process after its first periodic save: the folder is a PARTIAL one
    that --resume continues to the uninterrupted run's metrics.csv, byte for byte; every JSON
    written is strict. The uninterrupted run and the resume are done in this process."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    argv = [*TINY, "--progress", "2", "--save-state"]  # 2 chunks of 4 iterations
    full, cut = tmp_path / "full", tmp_path / "cut"
    assert sweep.main(argv + ["--out", str(full)]) == 0
    proc = subprocess.Popen([sys.executable, "-m", "experiments.sweep", *argv, "--out", str(cut), "--save-every", "0"],
                            cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 600
        while not (cut / "config.json").is_file() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    saved = json.loads((cut / "config.json").read_text())
    assert saved["complete"] is False, "the sweep ended before it could be killed"
    assert saved["partial"]["iterations_by_program"]["cartpole-0"] < 8
    assert sweep.main(["--resume", str(cut), "--progress", "2"]) == 0
    assert json.loads((cut / "config.json").read_text())["complete"] is True
    assert (cut / "metrics.csv").read_bytes() == (full / "metrics.csv").read_bytes()
    assert not list(tmp_path.glob("*.partial-*")) and not list(tmp_path.glob("*.old-*"))
    written = list(full.rglob("*.json")) + list(cut.rglob("*.json"))
    assert len(written) >= 2
    for path in written:
        _strict(path.read_text())
    assert _strict((full / "config.json").read_text())["hparams"][0]["epochs"] is None


def test_a_cut_off_orbax_state_is_named(tmp_path):
    import jax

    from experiments.runner import StateError, restore_program, save_program

    path = tmp_path / "state" / "cartpole-0"
    state = {"w": np.arange(6.0).reshape(2, 3)}
    save_program(path, state, {"env_steps": np.zeros((2, 1))})
    for f in path.rglob("*"):
        if f.is_file() and f.stat().st_size > 0:
            f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
    with pytest.raises(StateError, match="cartpole-0: the saved state cannot be read, it is cut off"):
        restore_program(path, jax.eval_shape(lambda: state))


def test_a_state_of_another_layout_is_named_as_such(tmp_path):
    """A complete save whose tree is not the program's (another profile or version): not "corrupt"."""
    import jax

    from experiments.runner import StateError, restore_program, save_program

    path = tmp_path / "state" / "cartpole-0"
    save_program(path, {"w": np.zeros(3)}, {"env_steps": np.zeros((1, 1))})
    with pytest.raises(StateError, match="cartpole-0: the saved state has another layout than this program's"):
        restore_program(path, jax.eval_shape(lambda: {"w": np.zeros(3), "b": np.zeros(2)}))
