#!/bin/bash
# issue 3: early_stop --preset paper on Hopper; issue 2: outer_lr --preset paper on Walker2d
# (8 seeds, 2M steps). Two learning processes sharing the card, each capped by --max-seconds.
source .device/common.sh
M=$(( $(left) - 45 )); export XLA_PYTHON_CLIENT_MEM_FRACTION=0.45
timeout $(( M + 35 )) python3 -m experiments.sweep early_stop --preset paper --env hopper --max-seconds $M \
  --progress 976 --out $OUT/es > $OUT/es.log 2>&1 &
timeout $(( M + 35 )) python3 -m experiments.sweep outer_lr --preset paper --env walker2d --max-seconds $M \
  --progress 40 --out $OUT/olr > $OUT/olr.log 2>&1 &
wait
cd $OUT && tar czf learn.tgz es olr 2>/dev/null; rm -rf es olr
for f in es olr; do echo "== $f"; grep -v -i -E "$F" $f.log | tail -n 8 | cut -c1-250; done
echo "elapsed $SECONDS s"
