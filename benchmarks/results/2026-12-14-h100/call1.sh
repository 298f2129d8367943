#!/bin/bash
# GPU call 1 (one card): raw physics, one ppo_jax run at Brax's Ant config (20M steps), the
# classic-config sweep vmapped over 1/16/64/256 runs against raw physics; then Brax PPO on Ant
# on the same card.
T=578; left() { echo $((T - SECONDS)); }
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee $OUT/card.txt
date -u | tee -a $OUT/card.txt
export PYTHONUNBUFFERED=1
F='warn|^\s*$|E0000|W0000|cuda_dnn|cuda_fft|cuda_blas'
timeout 370 python3 benchmarks/throughput.py --parts raw,train,sweep --train-envs brax_ant --steps 20000000 \
  --sweep-runs 1,16,64,256 --sweep-iterations 3 --out $OUT 2>&1 | grep -v -i -E "$F" > $OUT/throughput.log
sed '/ppo("humanoid"/d' .device/brax_anchor.py > /tmp/brax_ant.py
(cd $OUT && timeout $(left) python3 /tmp/brax_ant.py ppo) 2>&1 | grep -v -i -E "$F" > $OUT/brax.log
grep -E "^(RAW|TRAIN|SWEEP)" $OUT/throughput.log | cut -c1-300; grep -v "^RAW\|^TRAIN\|^SWEEP\|^|\|^#" $OUT/throughput.log | tail -n 4
grep -E "^PPO|step=" $OUT/brax.log | tail -n 3; echo "elapsed $SECONDS s"
