#!/bin/bash
# issue 4: soccer_humanoid at GPU scale: experiments.soccer_check trains plain PPO at 2048 envs
# for what BUDGET leaves (compiles counted; ~110 s kept for the paired evaluation and the copy
# back), then compares the trained policy's ball progress with random and untrained actions.
source .device/common.sh
[ -f /tmp/site_compiled ] || { python3 -m compileall -q -j 16 /tmp/site >/dev/null 2>&1; touch /tmp/site_compiled; }
timeout $(( $(left) - 5 )) python3 -m experiments.soccer_check --env soccer_humanoid --num-envs 2048 \
  --env-steps 50000000 --train-seconds $(( $(left) - 110 )) --out $OUT/soccer_humanoid 2>&1 \
  | grep --line-buffered -v -i -E "$F" > $OUT/soccer_humanoid.log
tail -n 3 $OUT/soccer_humanoid.log | cut -c1-300; cat $OUT/soccer_humanoid/result.md 2>/dev/null; echo "elapsed $SECONDS s"
