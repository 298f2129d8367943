#!/bin/bash
# GPU call 2 (one card): one ppo_jax run at Brax's Humanoid config (20M steps); then
# outer_lr --preset paper, 8 seeds, 1M steps, on Walker2d, Hopper and HalfCheetah: three
# processes sharing the card (each program is latency-bound), each capped by --max-seconds.
T=${BUDGET:-575}; left() { echo $((T - SECONDS)); }
nvidia-smi --query-gpu=name --format=csv,noheader; date -u
export PYTHONUNBUFFERED=1
F='warn|^\s*$|E0000|W0000|cuda_dnn|cuda_fft|cuda_blas'
timeout 200 python3 benchmarks/throughput.py --parts train --train-envs brax_humanoid --steps 20000000 \
  --out $OUT 2>&1 | grep -v -i -E "$F" > $OUT/humanoid.log
M=$(( $(left) - 45 )); export XLA_PYTHON_CLIENT_MEM_FRACTION=0.28
S="python3 -m experiments.sweep outer_lr --preset paper --seeds 8 --steps 1000000 --max-seconds $M --progress 40"
for e in walker2d hopper halfcheetah; do timeout $(( M + 35 )) $S --env $e --out $OUT/$e > $OUT/$e.log 2>&1 & done
wait
cd $OUT && tar czf outer_lr_paper.tgz walker2d hopper halfcheetah 2>/dev/null; rm -rf walker2d hopper halfcheetah
grep TRAIN humanoid.log | cut -c1-300
for f in walker2d hopper halfcheetah; do echo "== $f"; grep -v -i -E "$F" $f.log | grep -E "compiled|iter |PARTIAL|base PPO|outer-PPO|decay-PPO|rror" | tail -n 8 | cut -c1-250; done
echo "elapsed $SECONDS s"
