#!/bin/bash
# issue 2: what is left of the throughput table on one card: the classic-config sweep at 256
# runs (and 64 again, the baseline), then Humanoid at Brax's config (Brax's networks, 20M
# steps, cold compile) beside Brax PPO's Humanoid (../shared/anchors/brax_anchor.py, copied
# into .device/, Humanoid only), all without XLA flags.
source .device/common.sh
[ -f /tmp/site_compiled ] || { python3 -m compileall -q -j 16 /tmp/site >/dev/null 2>&1; touch /tmp/site_compiled; }
timeout 120 python3 benchmarks/throughput.py --parts sweep --sweep-runs 64,256 --sweep-iterations 4 --out $OUT/sweep \
  2>&1 | grep --line-buffered -v -i -E "$F" > $OUT/sweep.log
timeout 230 python3 benchmarks/throughput.py --parts raw,train --train-envs brax_humanoid --steps 20000000 --out $OUT/humanoid \
  2>&1 | grep --line-buffered -v -i -E "$F" > $OUT/humanoid.log
sed '/ppo("ant"/d' .device/brax_anchor.py > /tmp/brax_humanoid.py
(cd $OUT && timeout $(( $(left) - 3 )) python3 /tmp/brax_humanoid.py ppo) 2>&1 | grep --line-buffered -v -i -E "$F" > $OUT/brax_humanoid.log
grep -h -E "^(SWEEP|RAW|TRAIN)" $OUT/sweep.log $OUT/humanoid.log | cut -c1-300; grep -E "^PPO|step=" $OUT/brax_humanoid.log | tail -n 2; echo "elapsed $SECONDS s"
