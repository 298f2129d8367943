"""Checks that run before anything compiles, so that a sweep fails in a second, not after training.

Each raises ValueError with a one-line message naming the bad value and what is allowed:
  check_output     the run folder can be written (parent writable, not a file, not in the way)
  remove_stale     `<out>.partial-<pid>` pieces left by killed processes are removed
  check_disk       enough free disk for what will be saved
  check_plan       (with saved state) check_disk for every program of a Plan
  number           a command-line number: parsed, finite, named in the error
  read_json        a JSON file, naming the file when it is truncated or corrupt
and `strict_json` writes JSON without the non-standard NaN/Infinity literals.
"""
from __future__ import annotations

import json
import math
import os
import re
import shutil
import tempfile
from pathlib import Path

import numpy as np

# the pieces that write_run_folder, replace_folder and atomic writes leave beside a destination
_PIECE = re.compile(r"^(?P<name>.+)\.(?:partial|old|tmp)-(?P<pid>\d+)$")


def _nearest_existing(path: Path) -> Path:
    path = path.absolute()
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def check_output(out, *, overwrite: bool = False, replacing_own: bool = False) -> Path:
    """`out` as a Path once it is known to be writable as a run folder.

    replacing_own: out is the folder being resumed, which is replaced by the result.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out}: that is a file, not a folder; give a folder path")
    if out.exists() and not (overwrite or replacing_own):
        raise ValueError(f"--out {out}: exists; pass --overwrite or another --out")
    base = _nearest_existing(out.parent)
    if not base.is_dir():
        raise ValueError(f"--out {out}: {base} is a file, so no folder can be made under it")
    try:  # the only sure test of writability (permissions, read-only mounts, /proc) is to write
        probe = tempfile.mkdtemp(prefix=".ppo_jax-probe-", dir=base)
        os.rmdir(probe)
    except OSError as e:
        raise ValueError(f"--out {out}: cannot write in {base} ({e.strerror or e})") from None
    return out


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def stale_pieces(out) -> list[Path]:
    """Pieces beside `out` (`<out>.partial-<pid>`, `.old-<pid>`, `.tmp-<pid>`) of dead processes."""
    out = Path(out)
    if not out.parent.is_dir():
        return []
    found = []
    for path in sorted(out.parent.iterdir()):
        m = _PIECE.match(path.name)
        if m and m["name"] == out.name and int(m["pid"]) != os.getpid() and not _alive(int(m["pid"])):
            found.append(path)
    return found


def remove_stale(out, log=print) -> list[Path]:
    """Remove the stale pieces beside `out`, saying so in one line; returns what was removed.

    A kill between replace_folder's two renames leaves no `out` but its `.old-<pid>`: that one
    is moved back to `out` instead (the newest, if several).
    """
    out = Path(out)
    stale = stale_pieces(out)
    olds = [p for p in stale if ".old-" in p.name and p.is_dir()]
    if olds and not out.exists():
        back = max(olds, key=lambda p: p.stat().st_mtime)
        os.replace(back, out)
        stale.remove(back)
        log(f"moved {back.name} back to {out.name}: a kill had left it between two renames")
    for path in stale:
        shutil.rmtree(path, ignore_errors=True) if path.is_dir() else path.unlink(missing_ok=True)
    if stale:
        log(f"removed {len(stale)} piece(s) left by killed runs: {', '.join(p.name for p in stale)}")
    return stale


def check_disk(path, need_bytes: int, what: str = "the saved state") -> None:
    """Refuse when the disk under `path` has less free space than need_bytes (+10%)."""
    free = shutil.disk_usage(_nearest_existing(Path(path))).free
    if free < 1.1 * need_bytes:
        raise ValueError(f"{what} needs about {_size(need_bytes)} under {path}, but only {_size(free)} "
                         f"is free; free disk or give another --out")


def tree_bytes(tree) -> int:
    """Bytes of every array (or ShapeDtypeStruct, from jax.eval_shape) in a pytree."""
    import jax

    total = 0
    for x in jax.tree.leaves(tree):
        n = int(np.prod(x.shape, dtype=np.int64))
        if jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key):
            total += 8 * n  # a threefry key's data: two uint32
        else:
            total += n * np.dtype(x.dtype).itemsize
    return total


def available_memory(device=None) -> int | None:
    """Bytes a program may use on `device` (default: the first): the accelerator's limit, or the
    host's available memory for the CPU; None where it cannot be read."""
    import jax

    device = device or jax.devices()[0]
    stats = device.memory_stats() if device.platform != "cpu" else None
    if stats and "bytes_limit" in stats:
        return int(stats["bytes_limit"]) - int(stats.get("bytes_in_use", 0))
    try:
        with open("/proc/meminfo") as f:
            info = dict(line.split(":", 1) for line in f)
        return int(info["MemAvailable"].split()[0]) * 1024
    except (OSError, KeyError, ValueError):
        return None


ROLLOUT_FLOATS = 6  # per step besides obs and action: reward, two done flags, value, log-prob, return
MEMORY_MARGIN = 4  # XLA's temporaries beside state and rollout: gradients, minibatch copies, metrics


def run_bytes(config, trainer, hparams) -> tuple[int, int]:
    """(memory, saved-state bytes) one run of `config` takes, from jax.eval_shape of its init
    (no compile): MEMORY_MARGIN × (state + rollout of num_steps × num_envs × (obs + action +
    ROLLOUT_FLOATS) float32)."""
    import jax

    state = tree_bytes(jax.eval_shape(lambda: trainer.init(jax.random.key(0), hparams)))
    env = trainer.env
    rollout = config.num_steps * config.num_envs * (env.observation_size + env.action_size + ROLLOUT_FLOATS) * 4
    return MEMORY_MARGIN * (state + rollout), state


def check_plan(p, out, save_state: bool) -> None:
    """Refuse a Plan whose saved states (with save_state) will not fit on the disk under `out`;
    memory is experiments/memory.py's (it splits a program into groups that fit)."""
    from ppo_jax import make_trainer

    disk = 0
    for (env_name, key), cfg in p.configs.items():
        index = p.programs[key]
        _, state = run_bytes(cfg, make_trainer(cfg), p.hparams[index[0]])
        metrics = cfg.num_iterations * 64 * 8  # float64 metrics of one run, generously many
        disk += (state + metrics) * len(index)
    if save_state:
        check_disk(out, disk)


def _size(n: float) -> str:
    for unit in ("B", "KB", "MB", "GB", "TB"):
        if abs(n) < 1024 or unit == "TB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024


def number(flag: str, name: str, text: str) -> float:
    """`text` as a finite number, else a ValueError naming the flag and field (--set lr=abc)."""
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{flag} {name}={text}: {name} must be a number") from None
    if not math.isfinite(value):
        raise ValueError(f"{flag} {name}={text}: {name} must be a finite number")
    return value


def _finite(obj):
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def strict_json(obj, **kwargs) -> str:
    """json.dumps with every non-finite float written as null (JSON has no NaN or Infinity)."""
    return json.dumps(_finite(obj), allow_nan=False, **kwargs)


def read_json(path) -> dict:
    """The JSON object in `path`; ValueError naming the file when it is missing, cut off or corrupt."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except OSError as e:
        raise ValueError(f"{path}: cannot be read ({e.strerror or e})") from None
    if not text.strip():
        raise ValueError(f"{path}: the file is empty (cut off while it was written?)")
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not valid JSON at line {e.lineno}, column {e.colno} ({e.msg}); "
                         "the file is cut off or corrupt") from None
    if not isinstance(obj, dict):
        raise ValueError(f"{path}: expected a JSON object, found {type(obj).__name__}")
    return obj
