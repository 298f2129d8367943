"""File operations of the commands: atomic writes, folder replacement, CSV tables, library versions."""
from __future__ import annotations

import csv
import os
import shutil
import warnings
from pathlib import Path


def write_csv(path: Path, header: list[str], rows) -> None:
    """A CSV file of one header row and the given rows (each a list of str)."""
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(rows)


def library_versions() -> dict[str, str | None]:
    """Installed versions of the libraries a run's numbers depend on (None: not installed);
    a run resumed elsewhere records each piece's in `earlier`."""
    from importlib import metadata

    out = {}
    for name in ("jax", "jaxlib", "mujoco", "mujoco-mjx", "brax", "gymnax"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def write_atomic(path: Path, text: str) -> None:
    """Write `text` to a temporary file beside `path`, then rename it over `path`: a crash
    leaves either the old file or the new one, never a half-written one."""
    path = Path(path)
    tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def replace_folder(new, dst) -> Path:
    """Move the whole folder `new` to `dst`, replacing any folder there: the old one is moved
    aside to `<dst>.old-<pid>` and removed only once the new one is in place (and moved back if
    that move fails), so that a kill leaves dst, or the old folder beside it, never neither.
    Once the new folder is in place, an old one that cannot be removed is left with a warning
    rather than an error: the results are written either way."""
    new, dst = Path(new), Path(dst)
    if not dst.exists():
        os.replace(new, dst)
        return dst
    old = dst.with_name(f"{dst.name}.old-{os.getpid()}")
    os.replace(dst, old)
    try:
        os.replace(new, dst)
    except BaseException:
        os.replace(old, dst)
        raise
    shutil.rmtree(old, ignore_errors=True)
    if old.exists():
        warnings.warn(f"{dst} is written, but the folder it replaced could not be removed; "
                      f"delete {old} by hand", stacklevel=2)
    return dst


def fsync_tree(folder: Path):
    for path in folder.iterdir():
        if path.is_dir():
            fsync_tree(path)
            continue
        with open(path, "rb") as f:
            os.fsync(f.fileno())
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def folder_status(folder) -> str:
    """A run folder's progress from its config.json: "not started" (none yet), "partial" or "done"."""
    from experiments.preflight import read_json

    path = Path(folder) / "config.json"
    if not path.is_file():
        return "not started"
    return "done" if read_json(path).get("complete", True) else "partial"
