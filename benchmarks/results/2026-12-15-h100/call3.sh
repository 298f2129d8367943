#!/bin/bash
# issue 2, alone on the card, short: the classic-config sweep vmapped over 64 runs first (the
# target), then 16, 256 and 1 as time allows; JSON saved after each R.
source .device/common.sh
timeout $(( $(left) - 5 )) python3 benchmarks/throughput.py --parts sweep --sweep-runs 64,16,256,1 \
  --sweep-iterations 4 --out $OUT/sweep 2>&1 | grep -v -i -E "$F" > $OUT/sweep.log
grep -E "^SWEEP" $OUT/sweep.log | cut -c1-300; tail -n 2 $OUT/sweep.log | cut -c1-200; echo "elapsed $SECONDS s"
