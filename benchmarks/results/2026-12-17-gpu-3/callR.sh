#!/bin/bash
# issue 2: the Ant training program's cold compile (4096 envs, Brax's config), default against
# --xla_gpu_autotune_level=0 and against XLA command buffers for loops: benchmarks/compile_flags.py,
# one fresh process per mode, one card; each also times a 2-iteration chunk once compiled. Then
# the classic-config sweep at 64 runs (the baseline, 91.7% of raw on 2026-12-15) and 256 runs.
source .device/common.sh
[ -f /tmp/site_compiled ] || { python3 -m compileall -q -j 16 /tmp/site >/dev/null 2>&1; touch /tmp/site_compiled; }
timeout 230 python3 benchmarks/compile_flags.py --env brax_ant --envs 4096 --tries 1 2>&1 \
  | grep --line-buffered -v -i -E "$F" > $OUT/compile_flags.log
timeout $(( $(left) - 3 )) python3 benchmarks/throughput.py --parts sweep --sweep-runs 64,256 --sweep-iterations 4 --out $OUT/sweep \
  2>&1 | grep --line-buffered -v -i -E "$F" > $OUT/sweep.log
cut -c1-200 $OUT/compile_flags.log; grep -h "^SWEEP" $OUT/sweep.log | cut -c1-300; echo "elapsed $SECONDS s"
