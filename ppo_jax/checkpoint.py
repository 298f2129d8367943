"""Save and restore a TrainState (normalizer statistics included) with orbax.

A state is stored as a nested dict named by the pytree's own paths (`params/actor/...`,
`env_state/...`), without its zero-size arrays, which orbax refuses (an MJX model without
actuator state has `data.act` of shape [..., 0]; every faithful MJX task has one). So a state
restores whole across MJX versions whose Data differ only in such fields (4.1's `plastic`).
"""
from __future__ import annotations

from pathlib import Path

import jax
import numpy as np
import orbax.checkpoint as ocp


def _arrays(tree):
    # PRNG keys are stored as their raw uint32 data
    return jax.tree.map(lambda x: jax.random.key_data(x) if jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key)
                        else x, tree)


def _names(path) -> tuple[str, ...]:
    # a leaf's place as names ("params", "actor", ...); a bare array, the whole tree, is "value"
    return tuple(str(getattr(k, "name", getattr(k, "key", getattr(k, "idx", k)))) for k in path) or ("value",)


def _nested(tree) -> dict:
    """{name: {name: ... leaf}} of the tree's non-empty leaves."""
    out: dict = {}
    for path, leaf in jax.tree_util.tree_flatten_with_path(tree)[0]:
        if np.prod(np.shape(leaf)) == 0:
            continue
        *parents, last = _names(path)
        node = out
        for name in parents:
            node = node.setdefault(name, {})
        node[last] = leaf
    return out


def _zeros_of(metadata):
    """NumPy zeros shaped as a checkpoint's stored tree (its orbax metadata)."""
    if hasattr(metadata, "keys"):
        return {k: _zeros_of(metadata[k]) for k in metadata.keys()}
    return np.zeros(metadata.shape, metadata.dtype)


def save(path, state) -> Path:
    """Write `state` (any pytree of arrays, e.g. a TrainState, vmapped or not) to folder `path`."""
    path = Path(path).absolute()
    with ocp.StandardCheckpointer() as ckpt:
        ckpt.save(path, _nested(_arrays(state)))
        ckpt.wait_until_finished()
    return path


def _read_stored(ckpt, path) -> dict:
    """The checkpoint's nested dict as NumPy arrays, whatever state wrote it."""
    meta = ckpt.metadata(path)
    return ckpt.restore(path, _zeros_of(getattr(meta, "item_metadata", meta)))  # older orbax: the tree


def read(path) -> dict:
    """The stored tree of the checkpoint at `path` as nested dicts of NumPy arrays, without a
    target (so without building the state first; PRNG keys as their uint32 data)."""
    with ocp.StandardCheckpointer() as ckpt:
        return _read_stored(ckpt, Path(path).absolute())


def keep(path, dst, fields: tuple[str, ...] = ("params", "obs_stats")) -> Path:
    """Copy only these top-level fields of the checkpoint at `path` to a new one at `dst`.

    A trained policy needs its params and observation normalizer, a fraction of a whole
    TrainState (whose env state holds the MJX data of every env); `restore(dst, like,
    fields=fields)` reads it back.
    """
    path = Path(path).absolute()
    stored = read(path)
    missing = [f for f in fields if f not in stored]
    if missing:
        raise ValueError(f"{path}: the checkpoint has no {', '.join(missing)}; it has {', '.join(sorted(stored))}")
    return save(dst, {f: stored[f] for f in fields})


def restore(path, like, fields: tuple[str, ...] | None = None):
    """Read a state written by `save`, with the structure, shapes and dtypes of `like`
    (arrays, or `jax.ShapeDtypeStruct`s such as `jax.eval_shape` gives).

    fields: restore only these top-level fields (e.g. ("params", "obs_stats")), taken by name
    from whatever the checkpoint holds, and fill the others with zeros; for a state written
    by another version of the env's library, whose env_state differs, say.
    """
    raw_like = jax.eval_shape(_arrays, like)
    zeros = jax.tree.map(lambda x: np.zeros(x.shape, x.dtype), raw_like)
    with ocp.StandardCheckpointer() as ckpt:
        path = Path(path).absolute()
        # with fields, whatever the checkpoint holds, read as NumPy (so also on another device)
        if fields:
            stored = _read_stored(ckpt, path)
        else:
            stored = ckpt.restore(path, _nested(zeros))

    def take(keys, zero):
        names = _names(keys)
        if zero.size == 0 or (fields and names[0] not in fields):
            return zero
        node = stored
        for name in names:
            if name not in node:
                raise ValueError(f"{path}: the checkpoint has no {'/'.join(names)}")
            node = node[name]
        if np.shape(node) != zero.shape:
            raise ValueError(f"{path}: {'/'.join(names)} has shape {np.shape(node)}, expected {zero.shape}")
        return np.asarray(node, zero.dtype)

    raw = jax.tree_util.tree_map_with_path(take, zeros)
    return jax.tree.map(lambda r, x: jax.random.wrap_key_data(r) if jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key)
                        else r, raw, like)
