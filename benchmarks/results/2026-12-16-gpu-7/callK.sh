#!/bin/bash
# issue 4 then 2: Walker2d's classic paper run goes on under the caller's XLA_FLAGS (command
# buffers) for up to WBUDGET s, to completion if it gets there, then the early-exit line-search
# A/B on Humanoid-v5 at the classic width (512 envs), while then scan, each in its own process
# with half of what is left and without XLA_FLAGS, as the fourth session's Hopper and Walker2d A/B.
source .device/common.sh
[ -f /tmp/site_compiled ] || { python3 -m compileall -q -j 16 /tmp/site >/dev/null 2>&1; touch /tmp/site_compiled; }
BUDGET=${WBUDGET:-420} ENVS=walker2d bash .device/callE.sh
echo "walker2d piece done at $SECONDS s"
A="--envs 512 --steps 25 --repeats 2"; r=$(( (T - SECONDS - 8) / 2 ))
for v in while scan; do
  XLA_FLAGS= timeout $r python3 benchmarks/env_throughput.py humanoid $A --linesearch $v --out /tmp/ls/h$v 2>&1 | grep -v -i -E "$F" > $OUT/ls_h$v.log
  cp /tmp/ls/h$v/env_throughput.json $OUT/ls_h$v.json 2>/dev/null
done
for v in while scan; do echo "== humanoid $v"; grep -v "^\[" $OUT/ls_h$v.log | tail -n 5 | cut -c1-160; done
echo "elapsed $SECONDS s"
