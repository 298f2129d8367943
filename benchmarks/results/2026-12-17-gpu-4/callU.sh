#!/bin/bash
# issue 2: what the kinematics-only reset of Brax's Ant (envs.brax_mjx.kinematic_init, commit
# f422ed0) does on a GPU: benchmarks/compile_parts.py at 4096 envs (the run program's
# lower + compile with the start draw as it is, by Brax's full mjx.forward, and without it; one
# fresh process each), then Ant 20M steps end to end at Brax's config (67.6 / 69.8 s cold before, H100, 2026-12-15).
source .device/common.sh
[ -f /tmp/site_compiled ] || { python3 -m compileall -q -j 16 /tmp/site >/dev/null 2>&1; touch /tmp/site_compiled; }
timeout 260 python3 benchmarks/compile_parts.py --env brax_ant --envs 4096 --tries 1 2>&1 \
  | grep --line-buffered -v -i -E "$F" > $OUT/compile_parts.log
timeout $(( $(left) - 3 )) python3 benchmarks/throughput.py --parts train --train-envs brax_ant --out $OUT/ant20m \
  2>&1 | grep --line-buffered -v -i -E "$F" > $OUT/ant20m.log
cut -c1-300 $OUT/compile_parts.log; tail -n 4 $OUT/ant20m.log | cut -c1-300; echo "elapsed $SECONDS s"
