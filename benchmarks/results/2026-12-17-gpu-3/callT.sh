#!/bin/bash
# issue 2: Humanoid at Brax's config with Brax's networks (one ppo_jax run of 20M steps, cold
# compile; its raw physics is known: 884,000 env steps/s, anchor, H100; 915,658 on an H200)
# beside Brax PPO's Humanoid (../shared/anchors/brax_anchor.py, copied into .device/, Humanoid
# only) on the same card, no XLA flags. About 480 s.
source .device/common.sh
[ -f /tmp/site_compiled ] || { python3 -m compileall -q -j 16 /tmp/site >/dev/null 2>&1; touch /tmp/site_compiled; }
timeout 240 python3 benchmarks/throughput.py --parts train --train-envs brax_humanoid --steps 20000000 --out $OUT/humanoid \
  2>&1 | grep --line-buffered -v -i -E "$F" > $OUT/humanoid.log
sed '/ppo("ant"/d' .device/brax_anchor.py > /tmp/brax_humanoid.py
(cd $OUT && timeout $(( $(left) - 3 )) python3 /tmp/brax_humanoid.py ppo) 2>&1 | grep --line-buffered -v -i -E "$F" > $OUT/brax_humanoid.log
grep -h -E "^(RAW|TRAIN)" $OUT/humanoid.log | cut -c1-300; grep -E "^PPO|step=" $OUT/brax_humanoid.log | tail -n 2; echo "elapsed $SECONDS s"
