#!/bin/bash
# issue 2: callU.sh's two parts in the other order, for a short budget: Ant 20M steps end to
# end at Brax's config with the kinematics-only start draw (f422ed0; 67.6 / 69.8 s cold before,
# H100, 2026-12-15), then benchmarks/compile_parts.py at 4096 envs in what time is left.
source .device/common.sh
[ -f /tmp/site_compiled ] || { python3 -m compileall -q -j 16 /tmp/site >/dev/null 2>&1; touch /tmp/site_compiled; }
timeout $(( $(left) < 165 ? $(left) - 5 : 160 )) python3 benchmarks/throughput.py --parts train --train-envs brax_ant --out $OUT/ant20m \
  2>&1 | grep --line-buffered -v -i -E "$F" > $OUT/ant20m.log
[ $(left) -gt 60 ] && timeout $(( $(left) - 3 )) python3 benchmarks/compile_parts.py --env brax_ant --envs 4096 --tries 1 2>&1 \
  | grep --line-buffered -v -i -E "$F" > $OUT/compile_parts.log
tail -n 4 $OUT/ant20m.log | cut -c1-400; cut -c1-300 $OUT/compile_parts.log; echo "elapsed $SECONDS s"
