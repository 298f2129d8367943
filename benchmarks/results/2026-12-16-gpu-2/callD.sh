#!/bin/bash
# issue 4: raw physics at 4096 envs of every task not yet measured on a GPU, one at a time,
# default flags, 25 steps per timed run (one run after the first), JSON written after each task.
source .device/common.sh
(python3 -m compileall -q -j 16 /tmp/site >/dev/null 2>&1; echo "byte-compiled site in $SECONDS s")
{ nproc; uptime; } > $OUT/host.txt 2>&1
timeout $(( $(left) - 3 )) python3 benchmarks/env_throughput.py ant humanoid inverted_pendulum inverted_double_pendulum \
  swimmer reacher pusher thrower striker soccer_walker2d soccer_humanoid brax_humanoid \
  --envs 4096 --steps 25 --repeats 1 --out $OUT/raw 2>&1 | grep --line-buffered -v -i -E "$F" > $OUT/envs.log
uptime >> $OUT/host.txt; cut -c1-150 $OUT/envs.log | tail -n 40; echo "elapsed $SECONDS s"
