#!/bin/bash
# Last call of the day, ~200 s: raw physics of the faithful tasks one at a time, default flags,
# each phase's end printed (traced, compiled, first run), the JSON written after each task.
source .device/common.sh
(python3 -m compileall -q -j 16 /tmp/site >/dev/null 2>&1; echo "byte-compiled site in $SECONDS s") 
{ nproc; uptime; } > $OUT/host.txt 2>&1
timeout $(( $(left) - 3 )) python3 benchmarks/env_throughput.py hopper walker2d halfcheetah ant humanoid \
  --envs 4096 --steps 50 --repeats 1 --out $OUT/seq 2>&1 | grep --line-buffered -v -i -E "$F" > $OUT/envs.log
uptime >> $OUT/host.txt; cut -c1-150 $OUT/envs.log | tail -n 30; echo "elapsed $SECONDS s"
