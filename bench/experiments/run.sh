#!/usr/bin/env bash
# Timing of the paper's study (issue 13's targets: one trial under 60 s, --trials 20 under 10 minutes, on the
# 2-core machine). Prints the load average before each run (a loaded machine is slower: quote the figures measured
# at load < 1) and the stage times of the single run.
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release -q -p lusar
LUSAR=target/release/lusar
OUT=target/bench-experiments
mkdir -p "$OUT"
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
start=$(date +%s.%N)
"$LUSAR" experiment paper --out "$OUT/one" --force > /dev/null
end=$(date +%s.%N)
echo "one trial: $(echo "$end - $start" | bc) s"
sed -n '/## Stage times/,$p' "$OUT/one/tables.md"
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
start=$(date +%s.%N)
"$LUSAR" experiment paper --trials 20 --out "$OUT/trials" --force > /dev/null
end=$(date +%s.%N)
echo "--trials 20: $(echo "$end - $start" | bc) s"
