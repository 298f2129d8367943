#!/bin/bash
# issue 2: XLA command buffers (while/conditional included) in a training run: classic --preset
# paper on Hopper-v5, 2 seeds, 16,384 steps, twice in fresh processes (as callH without the flag).
source .device/common.sh
[ -f /tmp/site_compiled ] || { python3 -m compileall -q -j 16 /tmp/site >/dev/null 2>&1; touch /tmp/site_compiled; }
export PPO_JAX_CACHE_DIR=/tmp/cc_cb
A="classic --preset paper --env hopper --seeds 2 --steps 16384 --progress 2"
XLA_FLAGS=--xla_gpu_enable_command_buffer=FUSION,CUBLAS,CUBLASLT,CUSTOM_CALL,CUDNN,CONDITIONAL,WHILE \
  timeout $(( T - 10 )) python3 benchmarks/determinism.py --repeats 2 --out /tmp/det/cb -- $A 2>&1 | grep --line-buffered -v -i -E "$F" > $OUT/det_cb.log
cp /tmp/det/cb/determinism.json $OUT/det_cb.json 2>/dev/null
grep -E "compiled in|^\[determinism\]|repeat [0-9]:|IDENTICAL|DIFFERENT" $OUT/det_cb.log | cut -c1-200
echo "elapsed $SECONDS s"
