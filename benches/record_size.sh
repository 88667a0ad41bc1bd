#!/bin/bash
# Recording size: `sim record` next to a real-time `sim solver` (the default machine,
# models/excavator) driven by `sim script` (the trenching operator), 20 s; prints the
# recorder's summary line and the file size. Run from the workspace root:
#   benches/record_size.sh OUT.mcap [SIM_BINARY]      (default: target/debug/sim)
# MB per second of recording = file bytes / 1e6 / (states / 1000) (the solver at 1 kHz).
set -u
OUT=$1
SIM=${2:-target/debug/sim}
P=recsize$$
LOG=$(mktemp -d)
"$SIM" record --prefix $P --out "$OUT" --seconds 20 --core 1 --priority 60 > "$LOG/record" 2>&1 &
R=$!
sleep 1
"$SIM" solver --prefix $P --core 1 > "$LOG/solver" 2>&1 &
S=$!
sleep 1
"$SIM" script --prefix $P --seconds 30 > "$LOG/script" 2>&1 &
C=$!
wait $R
kill $C $S 2>/dev/null
wait $C $S 2>/dev/null
cat "$LOG/record"
ls -l "$OUT"
rm -rf "$LOG"
