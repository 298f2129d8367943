#!/bin/bash
# issue 2: XLA command buffers (WHILE, CONDITIONAL) in training, A/B on one card in one call:
# benchmarks/determinism.py (two fresh processes each, the second loading the first's program
# from the compile cache) of classic --preset paper on Hopper-v5, 2 seeds x 65,536 steps (32
# iterations), with the flag and without; steady-state env steps/s from each repeat's config.json.
source .device/common.sh
[ -f /tmp/site_compiled ] || { python3 -m compileall -q -j 16 /tmp/site >/dev/null 2>&1; touch /tmp/site_compiled; }
CB=--xla_gpu_enable_command_buffer=FUSION,CUBLAS,CUBLASLT,CUSTOM_CALL,CUDNN,CONDITIONAL,WHILE
A="classic --preset paper --env hopper --seeds 2 --steps 65536 --progress 4"
for v in cb plain; do
  [ $v = cb ] && export XLA_FLAGS=$CB || unset XLA_FLAGS
  PPO_JAX_CACHE_DIR=/tmp/cc_$v timeout $(( $(left) / 2 + 10 )) python3 benchmarks/determinism.py --repeats 2 --out $OUT/det_$v -- $A \
    2>&1 | grep --line-buffered -v -i -E "$F" > $OUT/det_$v.log
done
for v in cb plain; do echo "== $v"; tail -n 3 $OUT/det_$v.log | cut -c1-200
  for r in 0 1; do python3 -c "import json,sys; c=json.load(open(sys.argv[1])); print(sys.argv[1][-30:], json.dumps(c.get('timings')))" $OUT/det_$v/repeat-$r/config.json 2>&1 | cut -c1-300; done; done
echo "elapsed $SECONDS s"
