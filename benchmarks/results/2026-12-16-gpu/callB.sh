#!/bin/bash
# Why do MJX programs compile so slowly on the GPU (brax_humanoid > 104 s, 15 faithful tasks not
# compiled in 320 s with 8 threads)? Try XLA's autotuners off: A = fusion autotuner off,
# AB = A + gemm autotuning off. brax_hopper under each (compile time and steps/s against the
# default in this same call), then issue 4's table under AB with 8 compile threads, each task
# timed once compiled; then issue 2's Ant training at Brax's config under AB if time is left.
source .device/common.sh
A=--xla_gpu_experimental_enable_fusion_autotuner=false; B=--xla_gpu_autotune_level=0
for f in $A $B; do XLA_FLAGS=$f timeout 40 python3 -c "import jax.numpy as j; print(j.ones(2).sum())" >/dev/null 2>&1 && echo "accepted $f" || echo "REJECTED $f"; done > $OUT/flags.txt; cat $OUT/flags.txt
grep -q "REJECTED $A" $OUT/flags.txt && A=""; grep -q "REJECTED $B" $OUT/flags.txt && B=""
ET="python3 benchmarks/env_throughput.py --envs 4096 --repeats 2"
for v in default A AB; do
  case $v in default) X="";; A) X="$A";; AB) X="$A $B";; esac
  echo "--- brax_hopper, $v: XLA_FLAGS='$X', $(left) s left" >> $OUT/envs.log
  XLA_FLAGS="$X" timeout 80 $ET brax_hopper --out $OUT/h_$v 2>&1 | grep -v -i -E "$F" >> $OUT/envs.log
done
echo "--- every task, AB, 8 compile threads, $(left) s left" >> $OUT/envs.log
XLA_FLAGS="$A $B" timeout $(( $(left) - 100 )) $ET hopper walker2d halfcheetah ant humanoid inverted_pendulum \
  inverted_double_pendulum swimmer reacher soccer_walker2d soccer_humanoid pusher thrower striker brax_humanoid \
  --compile-workers 8 --out $OUT/par 2>&1 | grep -v -i -E "$F" >> $OUT/envs.log
echo "--- Ant train at Brax config, AB, $(left) s left" >> $OUT/envs.log
XLA_FLAGS="$A $B" timeout $(( $(left) - 3 )) python3 benchmarks/throughput.py --parts train --train-envs brax_ant \
  --steps 20000000 --cache-dir off --out $OUT/ant 2>&1 | grep -v -i -E "$F" >> $OUT/envs.log
rm -f $OUT/*/throughput.md
grep -v "cuda_timer" $OUT/envs.log | cut -c1-150 | tail -n 45; echo "elapsed $SECONDS s"
