#!/bin/bash
# issue 2: outer_lr --preset paper (base PPO, outer-PPO sigma 1.5, decay-PPO; 8 seeds each, 2M
# steps per run, one program) on Brax's MJX Walker2d, in pieces: a piece goes on from /tmp/olr
# (this machine, if still warm) or from the state the last piece brought back
# (.device/olr_state.tgz), and ends by --max-seconds; the folder (metrics, summary, plots) and
# its state come back each time. XLA command buffers for loops on, as Walker2d's classic run.
source .device/common.sh
[ -f /tmp/site_compiled ] || { python3 -m compileall -q -j 16 /tmp/site >/dev/null 2>&1; touch /tmp/site_compiled; }
export PPO_JAX_CACHE_DIR=/tmp/cc_olr
export XLA_FLAGS=--xla_gpu_enable_command_buffer=FUSION,CUBLAS,CUBLASLT,CUSTOM_CALL,CUDNN,CONDITIONAL,WHILE
D=/tmp/olr/olr_brax_walker2d
if [ ! -f $D/config.json ] && [ -f .device/olr_state.tgz ]; then mkdir -p /tmp/olr; tar xzf .device/olr_state.tgz -C /tmp/olr; fi
if [ -f $D/config.json ]; then args="--resume $D"; else args="outer_lr --preset paper --env brax_walker2d --save-state --out $D"; fi
grep -q '"complete": true' $D/config.json 2>/dev/null && args=""
echo "args: $args"
[ -n "$args" ] && timeout $(( $(left) - 15 )) python3 -m experiments.sweep $args --progress 40 --max-seconds $(( $(left) - 40 )) \
  2>&1 | grep --line-buffered -v -i -E "$F" > $OUT/olr.log
tar czf $OUT/olr_folder.tgz --exclude=state -C /tmp/olr olr_brax_walker2d
tar czf $OUT/olr_state.tgz -C /tmp/olr olr_brax_walker2d
ls -la $OUT; tail -n 5 $OUT/olr.log | cut -c1-200; grep -A6 "final return" $D/summary.md | head -20 | cut -c1-200; echo "elapsed $SECONDS s"
