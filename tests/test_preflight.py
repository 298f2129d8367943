"""The checks that run before compiling: output paths, stale pieces, disk, memory, numbers, JSON."""
import json
import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from experiments import preflight


def test_output_that_is_a_file_is_refused(tmp_path):
    f = tmp_path / "x"
    f.write_text("")
    with pytest.raises(ValueError, match="is a file, not a folder"):
        preflight.check_output(f, overwrite=True)


def test_existing_output_needs_overwrite(tmp_path):
    (tmp_path / "run").mkdir()
    with pytest.raises(ValueError, match="exists; pass --overwrite"):
        preflight.check_output(tmp_path / "run")
    assert preflight.check_output(tmp_path / "run", overwrite=True) == tmp_path / "run"
    assert preflight.check_output(tmp_path / "run", replacing_own=True) == tmp_path / "run"


def test_output_under_a_file_is_refused(tmp_path):
    (tmp_path / "f").write_text("")
    with pytest.raises(ValueError, match="is a file, so no folder"):
        preflight.check_output(tmp_path / "f" / "run")


def test_unwritable_output_is_refused():
    with pytest.raises(ValueError, match="cannot write in /proc"):
        preflight.check_output("/proc/x")


def test_new_nested_output_is_accepted_and_nothing_is_left(tmp_path):
    assert preflight.check_output(tmp_path / "a" / "b") == tmp_path / "a" / "b"
    assert list(tmp_path.iterdir()) == []


def test_stale_pieces_of_dead_processes_only(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    dead_pid = int(dead.stdout)
    stale = tmp_path / f"run.partial-{dead_pid}"
    (stale / "state-tmp").mkdir(parents=True)
    live = tmp_path / f"run.partial-{os.getppid()}"
    live.mkdir()
    other = tmp_path / f"other.partial-{dead_pid}"
    other.mkdir()
    lines = []
    assert preflight.remove_stale(tmp_path / "run", log=lines.append) == [stale]
    assert not stale.exists() and live.exists() and other.exists()
    assert len(lines) == 1 and stale.name in lines[0]
    assert preflight.remove_stale(tmp_path / "run", log=lines.append) == [] and len(lines) == 1


def test_disk_check(tmp_path):
    preflight.check_disk(tmp_path, 1)
    with pytest.raises(ValueError, match="needs about .* but only"):
        preflight.check_disk(tmp_path, 1 << 62)


def test_tree_bytes_counts_arrays_shapes_and_keys():
    tree = {"a": jnp.zeros((3, 4), jnp.float32), "b": jax.ShapeDtypeStruct((2,), jnp.int8),
            "k": jax.random.split(jax.random.key(0), 5)}
    assert preflight.tree_bytes(tree) == 48 + 2 + 5 * 8


def test_available_memory_is_positive():
    assert preflight.available_memory() > 0


@pytest.mark.parametrize("text, message", [("abc", "lr must be a number"), ("inf", "finite"),
                                           ("nan", "finite"), ("-inf", "finite"), ("", "a number")])
def test_bad_numbers_are_named(text, message):
    with pytest.raises(ValueError, match=f"--set lr={text}: .*{message}"):
        preflight.number("--set", "lr", text)
    assert preflight.number("--set", "lr", "1e-3") == 1e-3


def test_strict_json_has_no_nan_or_infinity():
    text = preflight.strict_json({"a": float("inf"), "b": [1.0, float("nan")], "c": {"d": -np.inf}, "e": 2})
    assert json.loads(text, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}")) == \
        {"a": None, "b": [1.0, None], "c": {"d": None}, "e": 2}


@pytest.mark.parametrize("content, message", [("", "empty"), ('{"a": "b', "line 1, column 7"),
                                              ("[1]", "expected a JSON object")])
def test_read_json_names_the_file(tmp_path, content, message):
    path = tmp_path / "config.json"
    path.write_text(content)
    with pytest.raises(ValueError, match=f"config.json: .*{message}"):
        preflight.read_json(path)
    with pytest.raises(ValueError, match="no such file"):
        preflight.read_json(tmp_path / "missing.json")
