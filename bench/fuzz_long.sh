#!/usr/bin/env bash
# A long libFuzzer run of the C runtime (tests/fuzz/fuzz_sepahrs.c), strict properties, both precisions at once.
# Usage: bash bench/fuzz_long.sh [SECONDS] [OUTPUT]     (default 1800 s = 30 min; OUTPUT default a new tmp folder)
# Needs clang with libFuzzer (Debian: clang libclang-rt-dev). Each precision runs in fork mode, one job,
# continuing after a crash (-ignore_crashes=1), so the run collects every failing input in OUTPUT/crashes_*.
# Prints the executions reached and each distinct failed property with its count and one reproducer file.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_TOTAL="${1:-1800}"
OUT="${2:-$(mktemp -d /tmp/sepahrs_fuzz.XXXXXX)}"
mkdir -p "$OUT"
python3 tests/fuzz/make_seeds.py "$OUT/seeds"
for precision in float double; do
  defines=""
  [ "$precision" = float ] && defines="-DSEPAHRS_FLOAT"
  flags=(-g -O1 -fno-sanitize-recover=all $defines -Iruntime/c -Igenerated/c -Itests/fuzz tests/fuzz/fuzz_sepahrs.c
         runtime/c/sepahrs.c "generated/c/sepahrs_filter_$precision.c" -lm)
  clang -fsanitize=fuzzer,address,undefined "${flags[@]}" -o "$OUT/fuzz_$precision"
  clang -fsanitize=address,undefined tests/fuzz/replay_main.c "${flags[@]}" -o "$OUT/replay_$precision"
  mkdir -p "$OUT/corpus_$precision" "$OUT/crashes_$precision"
  cp "$OUT"/seeds/* "$OUT/corpus_$precision/"
  "$OUT/fuzz_$precision" -fork=1 -ignore_crashes=1 -max_total_time="$SECONDS_TOTAL" -max_len=2048 \
    -artifact_prefix="$OUT/crashes_$precision/" "$OUT/corpus_$precision" >"$OUT/fuzz_$precision.log" 2>&1 &
done
wait
for precision in float double; do
  executions=$(grep -oE '^#[0-9]+' "$OUT/fuzz_$precision.log" | tail -n 1 | tr -d '#')
  crashes=$(find "$OUT/crashes_$precision" -type f | wc -l)
  echo "== $precision: ${executions:-0} executions in ${SECONDS_TOTAL} s, $crashes failing inputs"
  for crash in "$OUT/crashes_$precision"/*; do
    [ -e "$crash" ] || continue
    log=$("$OUT/replay_$precision" "$crash" 2>&1 >/dev/null || true)
    reason=$(grep -m1 -oE 'property failed: [^=]*|runtime error: .*|AddressSanitizer: [a-z-]+' <<<"$log" || true)
    echo "${reason:-passes now}|$crash"
  done | sort | awk -F'|' '{count[$1]++; file[$1]=$2} END {for (r in count) printf "  %5d  %s  e.g. %s\n", count[r], r, file[r]}'
done
echo "output: $OUT (replay one with: $OUT/replay_float FILE; trace: add -DSEPAHRS_FUZZ_TRACE to a gcc build)"
