#!/bin/bash
# issue 4: soccer_humanoid at GPU scale, as ../2026-12-16-gpu-8/callM.sh but with soccer_check
# as of 936b1bc: its evaluation compiles before training, so --train-seconds leaves only the
# evaluation's run time (45 s kept for it and the copy back), and the trained policy and
# training.json come back as soccer_humanoid_policy.tgz even if the evaluation does not finish
# (`python -m experiments.soccer_check --evaluate-only --out <folder>` evaluates it elsewhere).
source .device/common.sh
[ -f /tmp/site_compiled ] || { python3 -m compileall -q -j 16 /tmp/site >/dev/null 2>&1; touch /tmp/site_compiled; }
timeout $(( $(left) - 8 )) python3 -m experiments.soccer_check --env soccer_humanoid --num-envs 2048 \
  --env-steps 50000000 --train-seconds $(( $(left) - 45 )) --out /tmp/soccer_humanoid 2>&1 \
  | grep --line-buffered -v -i -E "$F" > $OUT/soccer_humanoid.log
[ -f /tmp/soccer_humanoid/training.json ] && tar czf $OUT/soccer_humanoid_policy.tgz -C /tmp soccer_humanoid
cp /tmp/soccer_humanoid/result.{json,md} $OUT/ 2>/dev/null
tail -n 3 $OUT/soccer_humanoid.log | cut -c1-300; cat $OUT/result.md 2>/dev/null; echo "elapsed $SECONDS s"
