#!/bin/bash
# issue 2: ppo_jax against Brax PPO on Ant at Brax's config (4096 envs, 20M steps), one card,
# one call: raw physics + one ppo_jax run under XLA command buffers (WHILE, CONDITIONAL), Brax
# PPO (../shared/anchors/brax_anchor.py, Ant only) under the same flag, then the ppo_jax run
# again without the flag (the A/B on the same card). Compiles cold (no cache) in every part.
source .device/common.sh
[ -f /tmp/site_compiled ] || { python3 -m compileall -q -j 16 /tmp/site >/dev/null 2>&1; touch /tmp/site_compiled; }
sed '/ppo("humanoid"/d' .device/brax_anchor.py > /tmp/brax_ant.py   # ../shared/anchors/brax_anchor.py, copied into .device/
CB=--xla_gpu_enable_command_buffer=FUSION,CUBLAS,CUBLASLT,CUSTOM_CALL,CUDNN,CONDITIONAL,WHILE
XLA_FLAGS=$CB timeout 210 python3 benchmarks/throughput.py --parts raw,train --train-envs brax_ant \
  --steps 20000000 --out $OUT/cb 2>&1 | grep --line-buffered -v -i -E "$F" > $OUT/cb.log
(cd $OUT && XLA_FLAGS=$CB timeout 230 python3 /tmp/brax_ant.py ppo) 2>&1 | grep --line-buffered -v -i -E "$F" > $OUT/brax_cb.log
timeout $(( $(left) - 3 )) python3 benchmarks/throughput.py --parts train --train-envs brax_ant \
  --steps 20000000 --out $OUT/plain 2>&1 | grep --line-buffered -v -i -E "$F" > $OUT/plain.log
grep -h -E "^(RAW|TRAIN)" $OUT/cb.log $OUT/plain.log | cut -c1-300; grep -E "^PPO|step=" $OUT/brax_cb.log | tail -n 2; echo "elapsed $SECONDS s"
