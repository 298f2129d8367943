"""Save and restore a TrainState (normalizer statistics included) with orbax."""
from __future__ import annotations

from pathlib import Path

import jax
import numpy as np
import orbax.checkpoint as ocp


def _arrays(tree):
    # PRNG keys are stored as their raw uint32 data
    return jax.tree.map(lambda x: jax.random.key_data(x) if jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key)
                        else x, tree)


def _stored(leaves) -> dict:
    # orbax refuses zero-size arrays (an MJX model without actuator state has data.act of shape
    # [..., 0]), so only the others are written, keyed by their place among the tree's leaves
    return {f"{i:05d}": x for i, x in enumerate(leaves) if np.prod(x.shape) > 0}


def save(path, state) -> Path:
    """Write `state` (any pytree of arrays, e.g. a TrainState, vmapped or not) to folder `path`."""
    path = Path(path).absolute()
    with ocp.StandardCheckpointer() as ckpt:
        ckpt.save(path, _stored(jax.tree.leaves(_arrays(state))))
        ckpt.wait_until_finished()
    return path


def restore(path, like):
    """Read a state written by `save`, with the structure, shapes and dtypes of `like`
    (arrays, or `jax.ShapeDtypeStruct`s such as `jax.eval_shape` gives)."""
    leaves, tree = jax.tree.flatten(jax.eval_shape(_arrays, like))
    leaves = [np.zeros(x.shape, x.dtype) for x in leaves]
    with ocp.StandardCheckpointer() as ckpt:
        stored = ckpt.restore(Path(path).absolute(), _stored(leaves))
    raw = jax.tree.unflatten(tree, [stored.get(f"{i:05d}", x) for i, x in enumerate(leaves)])
    return jax.tree.map(lambda r, x: jax.random.wrap_key_data(r) if jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key)
                        else r, raw, like)
