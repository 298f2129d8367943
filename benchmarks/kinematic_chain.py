"""Cost of MJX's forward kinematics against the depth of the body tree, on one device.

    python benchmarks/kinematic_chain.py [--depths 2,4,6,7,8,9,10] [--repeats 20] [--out DIR]

Each model is a chain of `depth` hinged capsules, every body the child of the one before
(Pusher's, Thrower's and Striker's trees are 10 bodies deep, Hopper's 4, Humanoid's 6).
For each depth: `mjx.kinematics` jitted
on one unbatched state, its compile timed apart, then the median of --repeats calls. The
compiled program's operation count is reported too.

Under jaxlib 0.10 on a CPU, XLA's fusion emitters made the time grow about threefold per level
past depth 5; the loop emitter (`import envs` selects it there, see envs/__init__.py) keeps it
flat. Compare the two with XLA_FLAGS=--xla_cpu_use_fusion_emitters=true against the default.
Prints a table; writes kinematic_chain.json to --out (default $OUT, else runs/).
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import time
from pathlib import Path

import envs  # noqa: F401  (first: it sets the XLA flag that this benchmark is about)
import jax
import mujoco
import numpy as np
from mujoco import mjx

from experiments.report import write_atomic


def chain_xml(depth: int) -> str:
    """MJCF of `depth` hinged capsules in a chain, the axes alternating between x and y."""
    opening = "".join(f'<body pos="0 0 0.1"><joint type="hinge" axis="{i % 2} {1 - i % 2} 0"/>'
                      f'<geom type="capsule" fromto="0 0 0 0 0 0.1" size="0.02"/>' for i in range(depth))
    return f"<mujoco><worldbody>{opening}{'</body>' * depth}</worldbody></mujoco>"


def kinematics_time(depth: int, repeats: int) -> dict:
    """Compile and median call time (s) of jitted `mjx.kinematics` on a `depth`-link chain."""
    model = mjx.put_model(mujoco.MjModel.from_xml_string(chain_xml(depth)))
    data = mjx.make_data(model)
    fn = jax.jit(lambda d: mjx.kinematics(model, d))
    t = time.perf_counter()
    compiled = fn.lower(data).compile()
    compile_s = time.perf_counter() - t
    jax.block_until_ready(compiled(data))
    calls = []
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(compiled(data))
        calls.append(time.perf_counter() - t)
    hlo = compiled.as_text()
    return {"depth": depth, "compile_s": compile_s, "call_s": float(np.median(calls)),
            "hlo_lines": hlo.count("\n")}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--depths", default="2,4,6,7,8,9,10", help="comma-separated chain depths")
    p.add_argument("--repeats", type=int, default=20)
    p.add_argument("--out", default=os.environ.get("OUT") or "runs")
    args = p.parse_args(argv)
    try:
        depths = [int(d) for d in args.depths.split(",")]
    except ValueError:
        p.error(f"--depths {args.depths!r}: expected comma-separated integers, e.g. 2,4,8")
    if min(depths) < 1 or args.repeats < 1:
        p.error(f"--depths must all be >= 1 and --repeats >= 1, got {args.depths!r} and {args.repeats}")

    device = jax.devices()[0]
    flags = os.environ.get("XLA_FLAGS", "")
    print(f"device: {device.platform} {device.device_kind}; XLA_FLAGS={flags!r}; median of {args.repeats} calls")
    print(f"{'depth':>5}{'call ms':>12}{'compile s':>11}{'HLO lines':>11}")
    rows = []
    for depth in depths:
        row = kinematics_time(depth, args.repeats)
        rows.append(row)
        print(f"{depth:>5}{row['call_s'] * 1e3:>12.3f}{row['compile_s']:>11.2f}{row['hlo_lines']:>11}", flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result = {"date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
              "device": f"{device.platform} {device.device_kind}", "jax": jax.__version__,
              "mujoco": mujoco.__version__, "xla_flags": flags, "args": vars(args), "results": rows}
    write_atomic(out / "kinematic_chain.json", json.dumps(result, indent=2))
    print(f"wrote {out / 'kinematic_chain.json'}")


if __name__ == "__main__":
    main()
