#!/bin/bash
# issue 2: is a GPU training run reproducible? classic --preset paper on Hopper-v5 (2 seeds, 16,384
# steps: 8 iterations), the same command twice in fresh processes, as is and with XLA's
# deterministic-ops flag; then Walker2d's classic paper run goes on with what is left.
source .device/common.sh
[ -f /tmp/site_compiled ] || { python3 -m compileall -q -j 16 /tmp/site >/dev/null 2>&1; touch /tmp/site_compiled; }
export PPO_JAX_CACHE_DIR=/tmp/cc
A="classic --preset paper --env hopper --seeds 2 --steps 16384 --progress 2"
timeout 200 python3 benchmarks/determinism.py --repeats 2 --out /tmp/det/plain -- $A 2>&1 | grep --line-buffered -v -i -E "$F" > $OUT/det_plain.log
XLA_FLAGS=--xla_gpu_deterministic_ops=true timeout 170 python3 benchmarks/determinism.py --repeats 2 --out /tmp/det/flag -- $A 2>&1 | grep --line-buffered -v -i -E "$F" > $OUT/det_flag.log
for v in plain flag; do cp /tmp/det/$v/determinism.json $OUT/det_$v.json 2>/dev/null; done
echo "determinism done at $SECONDS s"
BUDGET=$(( T - SECONDS )) ENVS=walker2d bash .device/callE.sh
for v in plain flag; do echo "== $v"; grep -E "compiled in|^\[determinism\]|repeat [0-9]:|IDENTICAL|DIFFERENT" $OUT/det_$v.log | cut -c1-200; done
