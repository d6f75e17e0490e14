#!/bin/sh
# The C quickstart: build libsepahrs.a and runtime/c/example.c with runtime/c/Makefile, then run the example
# (a sensor turning at a constant rate, simulated with the paper's kernels and estimated with the runtime;
# it prints the estimate, the truth, the estimated gyroscope bias and the structs' sizes, exit 0 when no
# status flag was raised). Needs a C compiler and make; run it from anywhere:
#   sh docs/examples/c_quickstart.sh                      double precision, built into runtime/c/build/double/
#   PRECISION=float sh docs/examples/c_quickstart.sh      single precision, into runtime/c/build/float/
#   BUILD=/tmp/sepahrs-c sh docs/examples/c_quickstart.sh another build folder
# Your own program links the same way: cc -Iruntime/c -Igenerated/c app.c -Lruntime/c/build/double -lsepahrs -lm
set -eu
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
PRECISION=${PRECISION:-double}
BUILD=${BUILD:-$ROOT/runtime/c/build/$PRECISION}
make -C "$ROOT/runtime/c" PRECISION="$PRECISION" BUILD="$BUILD"
echo "\$ $BUILD/example"
exec "$BUILD/example"
