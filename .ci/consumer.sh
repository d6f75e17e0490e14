#!/usr/bin/env bash
# The C library as a user gets it: runtime/c installed into temporary prefixes by `make install` and by
# `cmake --install` (both precisions side by side), then runtime/c/example.c built against the installed files
# with pkg-config alone, with CMake find_package(sepahrs) (tests/consumer/) and with add_subdirectory, and run.
# The library builds with CI's flags (warnings as errors). Needs make, cmake, pkg-config and a C compiler.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cc=${CC:-cc}
example=$root/runtime/c/example.c
version=$(sed -n 's/^#define SEPAHRS_VERSION "\(.*\)"$/\1/p' runtime/c/sepahrs.h)

# Runs the example built as $1 and checks it reports the precision $2.
check_example() {
  local status=0
  "$1" >"$work/out" || status=$?
  [ "$status" = 0 ] || { cat "$work/out"; echo "FAIL: $1 exited $status" >&2; exit 1; }
  grep -q "($2)" "$work/out" || { cat "$work/out"; echo "FAIL: $1 is not $2 precision" >&2; exit 1; }
  echo "ok: $3"
}

# Builds the example with pkg-config module $1 from the prefix $2 as $3.
pkg_config_build() {
  local path
  path=$(find "$2" -type d -name pkgconfig | paste -sd: -)
  [ "$(PKG_CONFIG_PATH=$path pkg-config --modversion "$1")" = "$version" ] || {
    echo "FAIL: pkg-config $1 in $2 is not version $version" >&2; exit 1; }
  # shellcheck disable=SC2046  # pkg-config's output is a list of flags
  "$cc" -std=c99 -pedantic -Wall -Wextra -Werror $(PKG_CONFIG_PATH=$path pkg-config --cflags "$1") "$example" \
    $(PKG_CONFIG_PATH=$path pkg-config --libs "$1") -o "$3"
}

# Configures and builds tests/consumer into $1 with the extra CMake arguments after it.
consumer_build() {
  local build=$1
  shift
  cmake -S tests/consumer -B "$build" -DEXAMPLE="$example" "$@" >/dev/null
  cmake --build "$build" -j2 >/dev/null
}

for precision in double float; do
  name=sepahrs
  [ "$precision" = float ] && name=sepahrs_float

  make -s -j2 -C runtime/c install WERROR=1 PRECISION="$precision" BUILD="$work/make-$precision" \
    PREFIX="$work/make-prefix" >/dev/null
  pkg_config_build "$name" "$work/make-prefix" "$work/make-$precision.bin"
  check_example "$work/make-$precision.bin" "$precision" "make install, pkg-config $name"

  cmake -S runtime/c -B "$work/cmake-$precision" -DSEPAHRS_PRECISION="$precision" -DSEPAHRS_WERROR=ON \
    -DSEPAHRS_BUILD_EXAMPLE=OFF >/dev/null
  cmake --build "$work/cmake-$precision" -j2 >/dev/null
  cmake --install "$work/cmake-$precision" --prefix "$work/cmake-prefix" >/dev/null
  consumer_build "$work/consumer-$precision" -DCMAKE_PREFIX_PATH="$work/cmake-prefix" \
    -DSEPAHRS_PRECISION="$precision" -DSEPAHRS_VERSION="$version"
  check_example "$work/consumer-$precision/consumer" "$precision" "cmake --install, find_package(sepahrs $version), $precision"
  pkg_config_build "$name" "$work/cmake-prefix" "$work/cmake-$precision.bin"
  check_example "$work/cmake-$precision.bin" "$precision" "cmake --install, pkg-config $name"
done

# add_subdirectory builds the library, not its example.
consumer_build "$work/subdirectory" -DSEPAHRS_SOURCE="$root/runtime/c"
[ ! -e "$work/subdirectory/sepahrs/example" ] || { echo "FAIL: add_subdirectory built the example" >&2; exit 1; }
check_example "$work/subdirectory/consumer" double "add_subdirectory, no example of its own"

# DESTDIR stages the files; the pkg-config file names the final prefix.
make -s -C runtime/c install BUILD="$work/make-double" PREFIX=/opt/sepahrs DESTDIR="$work/stage" >/dev/null
grep -qx 'prefix=/opt/sepahrs' "$work/stage/opt/sepahrs/lib/pkgconfig/sepahrs.pc"
test -f "$work/stage/opt/sepahrs/lib/libsepahrs.a" -a -f "$work/stage/opt/sepahrs/include/sepahrs.h"
DESTDIR="$work/cmake-stage" cmake --install "$work/cmake-double" --prefix /opt/sepahrs >/dev/null
find "$work/cmake-stage/opt/sepahrs" -name sepahrsConfig.cmake | grep -q .
grep -qx 'prefix=/opt/sepahrs' "$(find "$work/cmake-stage/opt/sepahrs" -name sepahrs.pc)"
echo "ok: DESTDIR staging (make, cmake)"
