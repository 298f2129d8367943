#!/bin/bash
# issue 2, alone on the card: one ppo_jax Ant run at Brax's config (Brax's network sizes) beside
# raw Ant, cold compile (cache empty), then the same run again with the compile cache warm;
# then the classic-config sweep at 1/16/64/256 runs vs raw physics with the time left.
source .device/common.sh
rm -rf /tmp/xc
timeout 120 python3 benchmarks/throughput.py --parts raw,train --train-envs brax_ant --steps 20000000 \
  --cache-dir /tmp/xc --out $OUT/ant 2>&1 | grep -v -i -E "$F" > $OUT/ant.log
timeout 70 python3 benchmarks/throughput.py --parts train --train-envs brax_ant --steps 20000000 \
  --cache-dir /tmp/xc --out $OUT/antwarm 2>&1 | grep -v -i -E "$F" > $OUT/antwarm.log
timeout $(( $(left) - 5 )) python3 benchmarks/throughput.py --parts sweep --sweep-runs 1,16,64,256 \
  --sweep-iterations 4 --out $OUT/sweep 2>&1 | grep -v -i -E "$F" > $OUT/sweep.log
grep -E "^(RAW|TRAIN)" $OUT/ant.log $OUT/antwarm.log | cut -c1-330; grep -E "^SWEEP" $OUT/sweep.log | cut -c1-300
rm -f $OUT/*/throughput.md; echo "elapsed $SECONDS s"
