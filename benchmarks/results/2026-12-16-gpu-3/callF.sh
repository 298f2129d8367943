#!/bin/bash
# issue 2: is a GPU training run reproducible? classic on Hopper-v5 (2 seeds, 8 iterations), the
# same command twice in fresh processes, first as is, then with XLA's deterministic-ops flag.
source .device/common.sh
export PPO_JAX_CACHE_DIR=/tmp/cc
A="classic --env hopper --seeds 2 --steps 16384 --progress 2"
timeout $(( $(left) / 2 )) python3 benchmarks/determinism.py --repeats 2 --out /tmp/det/plain -- $A 2>&1 | grep --line-buffered -v -i -E "$F" > $OUT/det_plain.log
XLA_FLAGS=--xla_gpu_deterministic_ops=true timeout $(( $(left) - 10 )) python3 benchmarks/determinism.py --repeats 2 --out /tmp/det/flag -- $A 2>&1 | grep --line-buffered -v -i -E "$F" > $OUT/det_flag.log
for v in plain flag; do cp /tmp/det/$v/determinism.json $OUT/det_$v.json 2>/dev/null; echo "== $v"; grep -E "compiled in|^\[determinism\]|repeat [0-9]:|IDENTICAL|DIFFERENT" $OUT/det_$v.log | cut -c1-200; done
echo "elapsed $SECONDS s"
