"""What XLA's GPU autotuning and command buffers cost in the Ant training program's compile.

    python -m benchmarks.compile_flags [--env brax_ant] [--envs 16] [--tries 2] [--out DIR]
    python -m benchmarks run compile_flags      # Brax's 4096 envs, one try each

Each try is a fresh Python process (no compile cache shared), alternating the modes below,
each its own XLA_FLAGS (appended to any already set) on Brax's Ant config from
`throughput.py` with --envs envs (4 iterations; 32 minibatches, 4 epochs):
  default    no flag
  autotune0  --xla_gpu_autotune_level=0 (no GEMM/fusion autotuning: XLA's heuristic choices)
  cb         --xla_gpu_enable_command_buffer=...,CONDITIONAL,WHILE (CUDA graphs for the loops too)
It prints, per try, the seconds from the start to a compiled `run` (init compiled and run,
then `run` lowered and compiled: what benchmarks.throughput reports as compile_s), and then the
steady-state env steps/s of a 2-iteration chunk (its second call), so that a flag that
compiles faster but trains slower shows it. The flags are GPU flags: jaxlib 0.10 on a CPU
accepts them, but what they measure is the GPU's.
"""
from __future__ import annotations

import os
import sys

from benchmarks import fresh

CB = "FUSION,CUBLAS,CUBLASLT,CUSTOM_CALL,CUDNN,CONDITIONAL,WHILE"  # XLA command buffers (CUDA graphs) of every kind
MODES = {"default": "", "autotune0": "--xla_gpu_autotune_level=0",
         "cb": f"--xla_gpu_enable_command_buffer={CB}"}


def one(mode: str, env: str, num_envs: int) -> float:
    os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {MODES[mode]}".strip()  # before jax starts
    import jax

    from benchmarks import throughput
    from ppo_jax import make_trainer

    cfg, hp = throughput.small_brax_ant(env, num_envs)
    _, seconds, _, second_s = throughput.two_chunks(make_trainer(cfg), jax.random.key(0), hp, 2, vmapped=False)
    print(f"NOTE {mode}: {2 * cfg.batch_size / second_s:,.0f} env steps/s in a 2-iteration chunk "
          f"({jax.devices()[0].device_kind})")
    return seconds


def describe(mode: str, seconds: float) -> str:
    return f"{mode:9s} start to a compiled run {seconds:.1f} s"


if __name__ == "__main__":
    sys.exit(fresh.main("benchmarks.compile_flags", __doc__, tuple(MODES), one, describe))
