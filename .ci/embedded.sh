#!/usr/bin/env bash
# Embedded readiness and hardening, standalone: bash .ci/embedded.sh   (.ci/run calls it)
#  1. installs the cross compiler, newlib, QEMU, clang (libFuzzer) and valgrind (Debian, one apt-get update);
#  2. cross-builds the float runtime for the Cortex-M4F and prints the size / stack report (fails on double maths);
#  3. runs tests/test_embedded.py and tests/test_properties.py with SEPAHRS_REQUIRE_EMBEDDED=1 (a missing tool
#     fails instead of skipping) and checks that nothing was skipped;
#  4. fuzzes the C runtime for FUZZ_SECONDS (default 30) per precision with libFuzzer + ASan + UBSan.
# Exits non-zero on any failure.
set -euo pipefail
cd "$(dirname "$0")/.."
FUZZ_SECONDS="${FUZZ_SECONDS:-30}"
START=$(date +%s)
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT

if [ -z "${SEPAHRS_APT_DONE:-}" ] && command -v apt-get >/dev/null 2>&1; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm \
    clang libclang-rt-dev valgrind gcc libc6-dev make >/dev/null
fi
python3 -c "import sepahrs, hypothesis" 2>/dev/null || python3 -m pip install -q -e '.[test]'

echo "== Cortex-M4F build and report"
make -s -C embedded BUILD="$WORK/m4f"

echo "== embedded and property tests"
SEPAHRS_REQUIRE_EMBEDDED=1 python3 -m pytest -q -rs -p no:cacheprovider tests/test_embedded.py \
  tests/test_properties.py | tee "$WORK/pytest.txt"
if grep -Eq "[0-9]+ skipped" "$WORK/pytest.txt"; then
  echo "FAIL: embedded tests were skipped" >&2
  exit 1
fi

echo "== libFuzzer, ${FUZZ_SECONDS} s per precision"
python3 tests/fuzz/make_seeds.py "$WORK/seeds"
for precision in float double; do
  defines=""
  [ "$precision" = float ] && defines="-DSEPAHRS_FLOAT"
  clang -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
    $defines -Iruntime/c -Igenerated/c -Itests/fuzz tests/fuzz/fuzz_sepahrs.c runtime/c/sepahrs.c \
    "generated/c/sepahrs_filter_$precision.c" -lm -o "$WORK/fuzz_$precision"
  mkdir -p "$WORK/corpus_$precision"
  cp "$WORK"/seeds/* "$WORK/corpus_$precision/"
  "$WORK/fuzz_$precision" -max_total_time="$FUZZ_SECONDS" -max_len=2048 -artifact_prefix="$WORK/crash_$precision-" \
    -print_final_stats=1 "$WORK/corpus_$precision" 2>"$WORK/fuzz_$precision.log" || {
      tail -n 40 "$WORK/fuzz_$precision.log" >&2
      for crash in "$WORK"/crash_"$precision"-*; do echo "reproducer (base64): $(base64 -w0 "$crash")" >&2; done
      echo "FAIL: the $precision fuzzer found a bug" >&2
      exit 1
    }
  echo "$precision: $(grep -o 'stat::number_of_executed_units: [0-9]*' "$WORK/fuzz_$precision.log") , no crash"
done
echo "embedded.sh: all checks passed in $(( $(date +%s) - START )) s"
