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


def save(path, state) -> Path:
    """Write `state` (any pytree of arrays, e.g. a TrainState, vmapped or not) to folder `path`."""
    path = Path(path).absolute()
    with ocp.StandardCheckpointer() as ckpt:
        ckpt.save(path, _arrays(state))
        ckpt.wait_until_finished()
    return path


def restore(path, like):
    """Read a state written by `save`, with the structure, shapes and dtypes of `like`
    (arrays, or `jax.ShapeDtypeStruct`s such as `jax.eval_shape` gives)."""
    target = jax.tree.map(lambda x: np.zeros(x.shape, x.dtype), jax.eval_shape(_arrays, like))
    with ocp.StandardCheckpointer() as ckpt:
        raw = ckpt.restore(Path(path).absolute(), target)
    return jax.tree.map(lambda r, x: jax.random.wrap_key_data(r) if jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key)
                        else r, raw, like)
