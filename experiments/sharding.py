"""The run axis over devices and hosts: a 1-D mesh named "runs", padding to a multiple of its
size, and the moves of a vmapped pytree between host arrays and the mesh.

Every leaf of a program's state, hyperparameters, seeds and metrics has the run axis first, so
one `NamedSharding(mesh, P("runs"))` places them all. On several processes (jax.distributed)
the mesh spans every process's devices; each process holds the runs of its own devices, and
`gather` brings every run back to every process.
"""
from __future__ import annotations

import numpy as np

AXIS = "runs"


def devices(count: int | None = None) -> list:
    """The first `count` of every process's devices (all when None); ValueError for a count
    below 1 or above what is visible."""
    import jax

    visible = jax.devices()
    if count is None:
        return visible
    local = jax.local_device_count()
    if not 1 <= count <= local:
        raise ValueError(f"--devices {count}: give 1 to {local} (the visible devices) or 'all'")
    taken: dict[int, int] = {}
    chosen = []
    for d in visible:
        if taken.get(d.process_index, 0) < count:
            taken[d.process_index] = taken.get(d.process_index, 0) + 1
            chosen.append(d)
    return chosen


def parse_devices(text: str | None) -> int | None:
    """--devices N|all as a count (None: all); ValueError naming the bad value."""
    if text is None or text == "all":
        return None
    try:
        return int(text)
    except ValueError:
        raise ValueError(f"--devices {text!r}: give a whole number of devices or 'all'") from None


def mesh(devs):
    """A 1-D Mesh named "runs" over `devs`."""
    from jax.sharding import Mesh

    return Mesh(np.asarray(devs), (AXIS,))


def runs_sharding(m):
    """The NamedSharding that splits a leaf's leading (run) axis over the mesh; on a mesh of one
    device, that device's SingleDeviceSharding, so the program is the unsharded one to the bit."""
    from jax.sharding import NamedSharding, PartitionSpec, SingleDeviceSharding

    if m.size == 1:
        return SingleDeviceSharding(m.devices.flat[0])
    return NamedSharding(m, PartitionSpec(AXIS))


def _is_key(x) -> bool:
    import jax

    return jax.dtypes.issubdtype(getattr(x, "dtype", np.float32), jax.dtypes.prng_key)


def pad(tree, n_pad: int):
    """Every leaf with `n_pad` copies of its last run appended along the run axis ([r] -> [r + n_pad])."""
    import jax
    import jax.numpy as jnp

    if not n_pad:
        return tree

    def one(x):
        if _is_key(x):
            data = np.asarray(jax.random.key_data(x))
            return jax.random.wrap_key_data(jnp.asarray(one(data)), impl=jax.random.key_impl(x))
        x = np.asarray(x)
        return np.concatenate([x, np.repeat(x[-1:], n_pad, axis=0)])
    return jax.tree.map(one, tree)


def take(tree, start: int, stop: int):
    """Runs start..stop of every leaf (host arrays)."""
    import jax

    return jax.tree.map(lambda x: x[start:stop], tree)


def concat(trees: list):
    """Host pytrees joined along the run axis."""
    import jax
    import jax.numpy as jnp

    if len(trees) == 1:
        return trees[0]

    def join(*xs):
        if _is_key(xs[0]):
            data = np.concatenate([np.asarray(jax.random.key_data(x)) for x in xs])
            return jax.random.wrap_key_data(jnp.asarray(data), impl=jax.random.key_impl(xs[0]))
        return np.concatenate([np.asarray(x) for x in xs])
    return jax.tree.map(join, *trees)


def place(tree, m):
    """Host arrays (every process holding the whole [r, ...]) as global arrays split over mesh
    `m` along the run axis; each process puts only its own devices' runs. r must divide by the
    mesh's size (runner.layout pads it)."""
    import jax

    sharding = runs_sharding(m)

    def one(x):
        if _is_key(x):
            data = place(np.asarray(jax.random.key_data(x)), m)
            return jax.random.wrap_key_data(data, impl=jax.random.key_impl(x))
        x = np.asarray(x)
        return jax.make_array_from_callback(x.shape, sharding, lambda index: x[index])
    return jax.tree.map(one, tree)


def gather(tree):
    """Global arrays as host NumPy arrays holding every run, on every process (PRNG keys stay
    key arrays, on this process's first device)."""
    import jax

    leaves = jax.tree.leaves(tree)
    if all(getattr(x, "is_fully_addressable", True) for x in leaves):
        data = jax.device_get(jax.tree.map(lambda x: jax.random.key_data(x) if _is_key(x) else x, tree))
    else:
        from jax.experimental import multihost_utils

        data = multihost_utils.process_allgather(
            jax.tree.map(lambda x: jax.random.key_data(x) if _is_key(x) else x, tree), tiled=True)
    return jax.tree.map(lambda d, x: jax.random.wrap_key_data(d, impl=jax.random.key_impl(x)) if _is_key(x)
                        else np.asarray(d), data, tree)


def replicated(x, m):
    """A host value every process holds, as a global array whole on every device of mesh `m`."""
    import jax
    from jax.sharding import NamedSharding, PartitionSpec, SingleDeviceSharding

    x = np.asarray(x)
    sharding = SingleDeviceSharding(m.devices.flat[0]) if m.size == 1 else NamedSharding(m, PartitionSpec())
    return jax.make_array_from_callback(x.shape, sharding, lambda index: x[index])


def abstract(tree, m):
    """ShapeDtypeStructs of a pytree's leaves, split over mesh `m` along the run axis: what a
    program is lowered with before its arguments are placed."""
    import jax

    sharding = runs_sharding(m)
    return jax.tree.map(lambda x: jax.ShapeDtypeStruct(x.shape, x.dtype, sharding=sharding), tree)


def distributed_args(coordinator: str | None, num_processes: int | None, process_id: int | None,
                     environ=None) -> tuple[str, int, int] | None:
    """(coordinator HOST:PORT, processes, this process's id) from the flags, else from
    $JAX_COORDINATOR_ADDRESS, $JAX_NUM_PROCESSES and $JAX_PROCESS_ID; None for one process.
    ValueError naming what is missing or out of range."""
    import os

    environ = os.environ if environ is None else environ
    if coordinator is None and num_processes is None and process_id is None:
        coordinator = environ.get("JAX_COORDINATOR_ADDRESS")
        if coordinator is None:
            return None
        num_processes, process_id = environ.get("JAX_NUM_PROCESSES"), environ.get("JAX_PROCESS_ID")
        if num_processes is None or process_id is None:
            raise ValueError("$JAX_COORDINATOR_ADDRESS is set: also set $JAX_NUM_PROCESSES and $JAX_PROCESS_ID")
        num_processes, process_id = int(num_processes), int(process_id)
    if coordinator is None or num_processes is None or process_id is None:
        raise ValueError("several processes need all of --coordinator HOST:PORT, --num-processes K and --process-id I")
    host, sep, port = coordinator.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ValueError(f"--coordinator {coordinator!r}: give HOST:PORT, e.g. 10.0.0.1:12345")
    if num_processes < 1 or not 0 <= process_id < num_processes:
        raise ValueError(f"--process-id {process_id} --num-processes {num_processes}: the id must be in "
                         f"0..{num_processes - 1}")
    return coordinator, num_processes, process_id


def initialize(coordinator: str, num_processes: int, process_id: int) -> None:
    """Join the processes of a run (jax.distributed) before JAX starts its backend; the CPU's
    collectives go through gloo."""
    import jax

    jax.config.update("jax_cpu_collectives_implementation", "gloo")
    jax.distributed.initialize(coordinator, num_processes, process_id)


def lead_decides(flag: bool) -> bool:
    """Process 0's `flag` on every process (a choice made by the clock, such as whether a chunk
    fits the deadline, must be the same everywhere); `flag` itself on one process."""
    import jax

    if jax.process_count() == 1:
        return flag
    from jax.experimental import multihost_utils

    return bool(multihost_utils.broadcast_one_to_all(np.int32(flag)))
