#!/bin/bash
# issue 2/4: the early-exit line search on the GPU. env_throughput at the classic width (512 envs)
# with ppo_jax's while loop, then MJX's scan (as every earlier GPU figure), then the while loop with
# XLA's command buffers for while/conditional; then Walker2d's classic paper run with what is left.
source .device/common.sh
[ -f /tmp/site_compiled ] || { python3 -m compileall -q -j 16 /tmp/site >/dev/null 2>&1; touch /tmp/site_compiled; }
E="hopper walker2d humanoid"; A="--envs 512 --steps 25 --repeats 2"
timeout 150 python3 benchmarks/env_throughput.py $E $A --linesearch while --out /tmp/ls/while 2>&1 | grep -v -i -E "$F" > $OUT/ls_while.log
timeout 150 python3 benchmarks/env_throughput.py $E $A --linesearch scan --out /tmp/ls/scan 2>&1 | grep -v -i -E "$F" > $OUT/ls_scan.log
XLA_FLAGS=--xla_gpu_enable_command_buffer=FUSION,CUBLAS,CUBLASLT,CUSTOM_CALL,CUDNN,CONDITIONAL,WHILE \
  timeout 100 python3 benchmarks/env_throughput.py hopper walker2d $A --linesearch while --out /tmp/ls/cb 2>&1 | grep -v -i -E "$F" > $OUT/ls_cb.log
for v in while scan cb; do cp /tmp/ls/$v/env_throughput.json $OUT/ls_$v.json 2>/dev/null; done
echo "A/B done at $SECONDS s"
BUDGET=$(( T - SECONDS )) ENVS=walker2d bash .device/callE.sh
for v in while scan cb; do echo "== $v"; grep -v "^\[" $OUT/ls_$v.log | tail -n 6 | cut -c1-160; done
