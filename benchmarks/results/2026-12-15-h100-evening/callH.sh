#!/bin/bash
# issue 4: raw physics of every task at 4096 envs (alone), JSON after each task;
# issue 2: one ppo_jax Ant run at Brax's config, 20M steps, alone: cold compile, then warm cache.
source .device/common.sh
XLA_FLAGS=--xla_cpu_use_fusion_emitters=false timeout 60 python3 -c "import jax, jax.numpy as j; print('cpu fusion-emitter flag accepted: jax', jax.__version__, j.ones(2, device=jax.devices('cpu')[0]).sum())" > $OUT/flag.txt 2>&1; tail -n 2 $OUT/flag.txt
timeout 250 python3 benchmarks/env_throughput.py brax_ant brax_hopper brax_humanoid hopper walker2d halfcheetah ant humanoid \
  inverted_pendulum swimmer reacher inverted_double_pendulum soccer_walker2d soccer_humanoid pusher thrower striker \
  --envs 4096 --out $OUT/envs 2>&1 | grep -v -i -E "$F" > $OUT/envs.log
rm -rf /tmp/xc
timeout $(( $(left) - 60 )) python3 benchmarks/throughput.py --parts train --train-envs brax_ant --steps 20000000 \
  --cache-dir /tmp/xc --out $OUT/ant 2>&1 | grep -v -i -E "$F" > $OUT/ant.log
timeout $(( $(left) - 3 )) python3 benchmarks/throughput.py --parts train --train-envs brax_ant --steps 20000000 \
  --cache-dir /tmp/xc --out $OUT/antwarm 2>&1 | grep -v -i -E "$F" > $OUT/antwarm.log
rm -f $OUT/*/throughput.md
tail -n 20 $OUT/envs.log | cut -c1-160; grep -h -E "^TRAIN" $OUT/ant.log $OUT/antwarm.log | cut -c1-300; echo "elapsed $SECONDS s"
