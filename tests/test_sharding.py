"""The run axis over several devices and processes: the same numbers as one device, padding,
resume on another device count, two processes through jax.distributed, memory groups.

The pytest process started JAX with one CPU device, so the sweeps run in child processes with
XLA_FLAGS=--xla_force_host_platform_device_count: one child (this file run as a script) does
every sweep of one process, two more the sweep over two processes. Programs of different per-device widths are
compiled differently and so round differently (see docs/architecture.md, "Devices and hosts"):
episode returns and env steps are compared bitwise, the losses and KL statistics to float rounding.
"""
from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from experiments import memory, sharding
from experiments.report import load_run_folder

ROOT = Path(__file__).parent.parent
SWEEP = ["classic", "--preset", "tiny", "--seeds", "6", "--progress", "2"]  # 6 runs, 2 chunks of 1 iteration
EXACT = ("env_steps", "episode_return", "episode_length")


def _env(devices: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    env["XLA_FLAGS"] = (env.get("XLA_FLAGS", "") + f" --xla_force_host_platform_device_count={devices}").strip()
    return env


def _assert_same(a: Path, b: Path, exact: bool = False) -> None:
    ra, rb = load_run_folder(a)["rows"], load_run_folder(b)["rows"]
    assert set(ra) == set(rb)
    for name in ra:
        if exact or name in EXACT or ra[name].dtype.kind not in "fc":
            np.testing.assert_array_equal(ra[name], rb[name], err_msg=name)
        else:  # float rounding: KL statistics are differences of nearly equal log-probabilities
            np.testing.assert_allclose(ra[name], rb[name], rtol=1e-4, atol=1e-6, err_msg=name)


def _sweeps(root: Path, limit: str) -> None:
    """The sweeps of one process on 4 devices, each into its folder under `root`: `four` and `one`
    device(s), `partial` cut on four (its config then kept as cut.json) and resumed on two,
    `groups` under a memory limit of `limit` bytes."""
    from experiments import plots, sweep

    plots.write_plots = lambda *a, **k: None  # the tests read no plot_*.png

    def run(*argv):
        assert sweep.main([str(a) for a in argv]) == 0, argv

    run(*SWEEP, "--out", root / "four", "--devices", "4")
    run(*SWEEP, "--out", root / "one", "--devices", "1")
    run(*SWEEP, "--out", root / "partial", "--devices", "4", "--save-state", "--max-seconds", "0.01")
    (root / "cut.json").write_text((root / "partial" / "config.json").read_text())
    run("--resume", root / "partial", "--devices", "2", "--progress", "2")
    run(*SWEEP, "--out", root / "groups", "--devices", "4", "--memory-limit", limit)


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    """The run folders of `_sweeps`, done in one child process with 4 forced CPU devices."""
    from ppo_jax import make_trainer
    from experiments.sweep import plan_of

    p = plan_of(SWEEP)
    (cfg,) = p.configs.values()
    per_run, state = memory.preflight.run_bytes(cfg, make_trainer(cfg), p.hparams[0])
    limit = 4 * per_run + 6 * state  # a group of 4 runs at work beside the 6 runs' states
    root = tmp_path_factory.mktemp("sharding")
    done = subprocess.run([sys.executable, __file__, str(root), str(limit)], env=_env(4), cwd=ROOT,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return root


@pytest.mark.slow
def test_four_devices_give_one_devices_metrics(folders):
    _assert_same(folders / "four", folders / "one")
    assert json.loads((folders / "one" / "config.json").read_text())["padded_runs"] == 0


@pytest.mark.slow
def test_six_runs_on_four_devices_are_padded_outside_the_results(folders):
    cfg = json.loads((folders / "four" / "config.json").read_text())
    assert (cfg["devices"], cfg["padded_runs"], len(cfg["runs"])) == (4, 2, 6)
    rows = load_run_folder(folders / "four")["rows"]
    assert sorted(set(rows["run"])) == list(range(6)) and sorted(set(rows["seed"])) == list(range(6))


@pytest.mark.slow
def test_a_folder_saved_on_four_devices_resumes_on_two(folders):
    assert json.loads((folders / "cut.json").read_text())["complete"] is False
    out = folders / "partial"
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["complete"] is True and cfg["timings"]["cartpole"]["devices"] == 2
    _assert_same(folders / "four", out, exact=True)  # programs split over 2 or 4 devices round alike


@pytest.mark.slow
def test_two_processes_give_one_processs_metrics(folders, tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "two"
    procs = [subprocess.Popen([sys.executable, "-m", "experiments.sweep", *SWEEP, "--out", str(out),
                               "--coordinator", f"127.0.0.1:{port}", "--num-processes", "2", "--process-id", str(i)],
                              env=_env(2), cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for i in range(2)]
    results = [p.communicate(timeout=600) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], results[0][1][-2000:] + results[1][1][-2000:]
    cfg = json.loads((out / "config.json").read_text())
    assert (cfg["processes"], cfg["devices"], cfg["padded_runs"]) == (2, 4, 2)
    _assert_same(folders / "four", out, exact=True)  # the same 4-device program, its devices in two processes


@pytest.mark.slow
def test_a_small_memory_limit_runs_in_groups_with_one_groups_metrics(folders):
    timing = next(iter(json.loads((folders / "groups" / "config.json").read_text())["timings"].values()))
    assert (timing["groups"], timing["padded_runs"]) == (2, 2)
    _assert_same(folders / "four", folders / "groups")


def test_layout_and_padding_rules():
    from experiments.runner import layout

    assert layout(8, 4) == (1, 8, 0) and layout(3, 1) == (1, 3, 0)  # no padding where the runs divide
    assert layout(6, 4) == (1, 8, 2) and layout(6, 1, 4) == (2, 4, 2) and layout(10, 4, 4) == (3, 4, 2)
    np.testing.assert_array_equal(sharding.pad(np.arange(3), 2), [0, 1, 2, 2, 2])


def test_memory_groups_or_refuses_before_compiling():
    assert memory.group_size(100, 8, 4, 10_000, "x") is None
    assert memory.group_size(100, 100_000, 4, 10_000, "x") == 100
    assert memory.group_size(100, 100_000, 1, None, "x") is None
    with pytest.raises(ValueError, match=r"the cartpole program: one run needs about 1000 B .* than the 2\.9 KB"):
        memory.group_size(1000, 10, 4, 3000, "the cartpole program")
    with pytest.raises(ValueError, match="--memory-limit 'abc'"):
        memory.parse_limit("abc")


def test_bad_device_and_process_flags_are_refused(capsys):
    from experiments import sweep

    for argv, message in ((["--devices", "0"], "--devices 0: give 1 to"), (["--devices", "two"], "--devices 'two'"),
                          (["--num-processes", "2"], "need all of --coordinator"),
                          (["--coordinator", "h", "--num-processes", "2", "--process-id", "0"], "give HOST:PORT"),
                          (["--coordinator", "h:1", "--num-processes", "2", "--process-id", "2"], "0..1")):
        assert sweep.main(["classic", "--preset", "tiny", *argv]) == 2
        assert message in capsys.readouterr().err
    assert sharding.distributed_args(None, None, None, environ={}) is None
    assert sharding.distributed_args(None, None, None, environ={"JAX_COORDINATOR_ADDRESS": "a:1", "JAX_NUM_PROCESSES": "2",
                                                                "JAX_PROCESS_ID": "1"}) == ("a:1", 2, 1)


if __name__ == "__main__":
    _sweeps(Path(sys.argv[1]), sys.argv[2])
