#!/bin/bash
# issue 4: soccer_humanoid_fast (envs.soccer.SoccerHumanoidFast: soccer_humanoid's body, observation
# and reward, only its shins and feet colliding, Euler for RK4) at GPU scale: its raw physics at 4096
# envs, then experiments.soccer_check at 2048 envs for the rest of the budget (45 s kept for the
# evaluation, compiled before training, and the copy back); the run folder comes back as a tgz
# for `--evaluate-only` elsewhere or `--resume` on the next machine.
source .device/common.sh
[ -f /tmp/site_compiled ] || { python3 -m compileall -q -j 16 /tmp/site >/dev/null 2>&1; touch /tmp/site_compiled; }
timeout 100 python3 benchmarks/env_throughput.py soccer_humanoid_fast --envs 4096 --steps 50 --repeats 1 --out $OUT/raw \
  2>&1 | grep --line-buffered -v -i -E "$F" > $OUT/raw.log
timeout $(( $(left) - 8 )) python3 -m experiments.soccer_check --env soccer_humanoid_fast --num-envs 2048 \
  --env-steps 200000000 --train-seconds $(( $(left) - 45 )) --out /tmp/soccer_humanoid_fast 2>&1 \
  | grep --line-buffered -v -i -E "$F" > $OUT/soccer_humanoid_fast.log
[ -f /tmp/soccer_humanoid_fast/training.json ] && tar czf $OUT/soccer_humanoid_fast_policy.tgz -C /tmp soccer_humanoid_fast
cp /tmp/soccer_humanoid_fast/result.{json,md} $OUT/ 2>/dev/null
tail -n 4 $OUT/raw.log | cut -c1-200; tail -n 3 $OUT/soccer_humanoid_fast.log | cut -c1-300; cat $OUT/result.md 2>/dev/null; echo "elapsed $SECONDS s"
