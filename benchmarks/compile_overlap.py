"""Time to a first trained chunk with init and run compiled one after the other or side by side.

    python benchmarks/compile_overlap.py [--env brax_ant] [--envs 16] [--tries 2]

Each try is a fresh Python process (no compile cache shared), alternating `seq` (jit init,
run it, then lower and compile `run` from its state, as the sweep and throughput.py do) and
`par` (`run` lowered from init's abstract output, `jax.eval_shape`, and the two XLA compiles
in two threads at once), on Brax's Ant config from `throughput.py` with --envs envs. Prints,
per try, the seconds from the start to the end of a first 2-iteration chunk.

2-core CPU, jax 0.10.2, 2026-12-15, defaults: seq 78.1 and 74.0 s, par 91.3 and 86.4 s: on two
cores the compiles only compete, so the library compiles one after the other. Whether a
many-core GPU host gains is not measured.
"""
from __future__ import annotations

import concurrent.futures
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))  # throughput, fresh_ab: scripts beside this one
import fresh_ab  # noqa: E402


def one(mode: str, env: str, num_envs: int) -> float:
    import jax

    import throughput
    from ppo_jax import make_trainer

    cfg, hp = throughput.small_brax_ant(env, num_envs)
    trainer, key = make_trainer(cfg), jax.random.key(0)
    init, run = jax.jit(trainer.init), jax.jit(trainer.run, static_argnums=2, donate_argnums=0)
    t = time.perf_counter()
    if mode == "seq":
        state = init(key, hp)
        compiled = run.lower(state, hp, 2).compile()
    else:
        with concurrent.futures.ThreadPoolExecutor(1) as pool:
            init_c = pool.submit(lambda: init.lower(key, hp).compile())
            compiled = run.lower(jax.eval_shape(init, key, hp), hp, 2).compile()
            state = init_c.result()(key, hp)
    jax.block_until_ready(compiled(state, hp))
    return time.perf_counter() - t


def describe(mode: str, seconds: float) -> str:
    return f"{mode}: {seconds:.1f} s to the end of a first 2-iteration chunk"


if __name__ == "__main__":
    fresh_ab.main(__file__, __doc__, ("seq", "par"), one, describe)
