#!/bin/bash
# issue 4: classic --preset paper (CleanRL settings, 8 seeds, 1M steps) on HalfCheetah, Hopper
# and Walker2d, three processes side by side on the one GPU (each env step is latency-bound at
# 512 envs), in pieces: each piece goes on from /tmp/cls (this machine, if still warm) or from
# the state the last piece brought back (.device/cls_<env>.tgz), and ends with --max-seconds.
source .device/common.sh
[ -f /tmp/site_compiled ] || { python3 -m compileall -q -j 16 /tmp/site >/dev/null 2>&1; touch /tmp/site_compiled; }
export PPO_JAX_CACHE_DIR=/tmp/cc XLA_PYTHON_CLIENT_MEM_FRACTION=0.25
# the compile cache of an earlier call on the same kind of card, if one came back (XLA keys its
# entries by device and version, so a stale one only misses)
CARD=$(nvidia-smi --query-gpu=name --format=csv,noheader | head -n 1 | tr -c 'A-Za-z0-9\n' _)
[ -d /tmp/cc ] || { [ -f .device/cc_$CARD.tgz ] && mkdir -p /tmp/cc && tar xzf .device/cc_$CARD.tgz -C /tmp/cc && echo "compile cache: $(ls /tmp/cc | wc -l) entries"; }
mkdir -p /tmp/cls; ENVS=${ENVS:-halfcheetah hopper walker2d}; PRESET=${PRESET:-paper}
for e in $ENVS; do
  if [ ! -f /tmp/cls/$e/config.json ] && [ -f .device/cls_$e.tgz ]; then tar xzf .device/cls_$e.tgz -C /tmp/cls; fi
  if [ -f /tmp/cls/$e/config.json ]; then
    grep -q '"complete": true' /tmp/cls/$e/config.json && { echo "$e complete"; continue; }
    args="--resume /tmp/cls/$e"
  else
    args="classic --preset $PRESET --env $e --save-state --out /tmp/cls/$e"
  fi
  echo "$e: $args"
  timeout $(( $(left) - 12 )) python3 -m experiments.sweep $args --progress 61 --max-seconds $(( $(left) - 75 )) \
    2>&1 | grep --line-buffered -v -i -E "$F" > $OUT/cls_$e.log &
done
wait
for e in $ENVS; do [ -d /tmp/cls/$e ] && tar czf $OUT/cls_$e.tgz -C /tmp/cls $e; done
tar czf /tmp/cc.tgz -C /tmp/cc . 2>/dev/null && [ $(stat -c %s /tmp/cc.tgz) -lt 12000000 ] && cp /tmp/cc.tgz $OUT/cc_$CARD.tgz
ls -la $OUT; for e in $ENVS; do echo "== $e"; tail -n 4 $OUT/cls_$e.log | cut -c1-160; done
echo "elapsed $SECONDS s"
