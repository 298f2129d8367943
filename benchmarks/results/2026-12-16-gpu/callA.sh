#!/bin/bash
# issue 4: raw physics of every faithful task and both soccer tasks at 4096 envs, compiled in
# 8 threads first, then timed one by one; brax_hopper timed alone first and again in the batch
# (a check on the parallel path against the anchor, 282,000). Then brax_humanoid alone, and
# the GPU's kinematics of deep trees, in what time is left. Also: does jaxlib 0.11.2 know
# --xla_gpu_deterministic_ops (for issue 2's determinism question)?
source .device/common.sh
XLA_FLAGS=--xla_gpu_deterministic_ops=true timeout 60 python3 -c "import jax, jax.numpy as j; print('gpu deterministic-ops flag accepted: jax', jax.__version__, j.ones(2).sum())" > $OUT/flag.txt 2>&1; tail -n 1 $OUT/flag.txt
timeout 90 python3 benchmarks/env_throughput.py brax_hopper --envs 4096 --repeats 2 --out $OUT/seq 2>&1 | grep -v -i -E "$F" > $OUT/envs.log
echo "--- parallel compile, $(left) s left" >> $OUT/envs.log
timeout $(( $(left) - 150 )) python3 benchmarks/env_throughput.py hopper walker2d halfcheetah ant humanoid inverted_pendulum \
  inverted_double_pendulum swimmer reacher pusher thrower striker soccer_walker2d soccer_humanoid brax_hopper \
  --envs 4096 --repeats 2 --compile-workers 8 --out $OUT/par 2>&1 | grep -v -i -E "$F" >> $OUT/envs.log
echo "--- brax_humanoid alone, $(left) s left" >> $OUT/envs.log
timeout $(( $(left) - 45 )) python3 benchmarks/env_throughput.py brax_humanoid --envs 4096 --repeats 2 --out $OUT/bh 2>&1 | grep -v -i -E "$F" >> $OUT/envs.log
echo "--- kinematic_chain, $(left) s left" >> $OUT/envs.log
timeout $(( $(left) - 3 )) python3 benchmarks/kinematic_chain.py --out $OUT/kin 2>&1 | grep -v -i -E "$F" >> $OUT/envs.log
cut -c1-120 $OUT/envs.log | tail -n 40; echo "elapsed $SECONDS s"
