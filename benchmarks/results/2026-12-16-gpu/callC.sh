#!/bin/bash
# Call B (an H200) timed nothing: brax_hopper alone ran past 80 s three times, where this
# morning's H100 did it in ~25 s. Is the host busy? Then raw physics one task at a time,
# default flags, each phase's end printed, the JSON written after each task.
source .device/common.sh
{ nproc; uptime; nvidia-smi --query-gpu=utilization.gpu,memory.used --format=csv,noheader; } > $OUT/host.txt 2>&1; cat $OUT/host.txt
timeout $(( $(left) - 3 )) python3 benchmarks/env_throughput.py brax_hopper hopper walker2d halfcheetah ant inverted_pendulum \
  swimmer reacher inverted_double_pendulum humanoid pusher soccer_walker2d --envs 4096 --repeats 1 --out $OUT/seq 2>&1 \
  | grep --line-buffered -v -i -E "$F" > $OUT/envs.log
uptime >> $OUT/host.txt; cut -c1-150 $OUT/envs.log | tail -n 40; echo "elapsed $SECONDS s"
