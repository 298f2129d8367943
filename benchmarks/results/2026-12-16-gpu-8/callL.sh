#!/bin/bash
# issue 4: ../2026-12-16-gpu-2/callE.sh (ENVS and BUDGET from the caller) between a restore and a
# save of its XLA compile cache (/tmp/cc): given .device/cc_<card>.tgz from an earlier call on the
# same kind of card, a resumed piece loads its program instead of compiling it; the cache comes
# back as $OUT/cc_<card>.tgz when under 12 MB. XLA keys its entries by device and version, so a
# stale cache only misses. BUDGET does not count the two tar steps (a few seconds).
CARD=$(nvidia-smi --query-gpu=name --format=csv,noheader | head -n 1 | tr -c 'A-Za-z0-9\n' _)
[ -d /tmp/cc ] || { [ -f .device/cc_$CARD.tgz ] && mkdir -p /tmp/cc && tar xzf .device/cc_$CARD.tgz -C /tmp/cc && echo "compile cache: $(ls /tmp/cc | wc -l) entries"; }
bash .device/callE.sh
tar czf /tmp/cc.tgz -C /tmp/cc . 2>/dev/null && [ $(stat -c %s /tmp/cc.tgz) -lt 12000000 ] && cp /tmp/cc.tgz $OUT/cc_$CARD.tgz
ls -la $OUT | grep cc_
