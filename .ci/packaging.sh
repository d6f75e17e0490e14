#!/usr/bin/env bash
# The packages as a user gets them: the sdist and, built from it, the wheel (python -m build, in a venv of its
# own); their contents checked (.ci/packaging_contents.py); the wheel installed in a fresh venv (NumPy from the
# registry, sepahrs only from the wheel), and from outside the repository: sepahrs --version, demo, run and
# evaluate; the installed C runtime built with its own Makefile and its example run.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python=$(command -v "${PYTHON:-python3}")  # absolute: PATH gets the venv below

step() { echo "--- $*"; }

step "build the sdist and the wheel from it"
"$python" -m venv "$work/builder"
"$work/builder/bin/python" -m pip install -q build
"$work/builder/bin/python" -m build -q --outdir "$work/dist" . >"$work/build.log" 2>&1 || { cat "$work/build.log"; exit 1; }
ls "$work/dist"
"$python" .ci/packaging_contents.py "$work"/dist/*.tar.gz "$work"/dist/*.whl

step "install the wheel in a fresh venv"
"$python" -m venv "$work/user"
# pyproject's [project] field $1 (a list: one item a word)
project() {
  "$python" -c "import tomllib; v = tomllib.load(open('$root/pyproject.toml', 'rb'))['project']['$1']
print(v if isinstance(v, str) else ' '.join(v))"
}
# shellcheck disable=SC2046  # one word per dependency
"$work/user/bin/python" -m pip install -q $(project dependencies)
"$work/user/bin/python" -m pip install -q --no-index --find-links "$work/dist" sepahrs
cd "$work"
export PATH="$work/user/bin:$PATH"

step "sepahrs --version"
version=$(sepahrs --version)
echo "$version"
[ "$version" = "sepahrs $(project version)" ] || { echo "FAIL: not pyproject's version $(project version)"; exit 1; }

step "sepahrs demo (no matplotlib installed)"
status=0
sepahrs demo --out "$work/demo" >"$work/demo.log" 2>&1 || status=$?
[ "$status" = 0 ] || { cat "$work/demo.log"; echo "FAIL: sepahrs demo exited $status"; exit 1; }
tail -3 "$work/demo.log"

step "sepahrs run and evaluate on a recording at rest, level, with the reference"
python - <<'EOF'
import numpy as np
n = 600  # 6 s at 100 Hz: level and still, the magnetometer reading [0, H, Z]
rows = np.column_stack([np.arange(n) / 100, np.zeros((n, 3)), np.tile([0, 0, 9.81], (n, 1)),
                        np.tile([0, 20.0, -44.0], (n, 1)), np.tile([1.0, 0, 0, 0], (n, 1))])
header = "t,gx,gy,gz,ax,ay,az,mx,my,mz,ref_w,ref_x,ref_y,ref_z"
np.savetxt("still.csv", rows, delimiter=",", header=header, comments="", fmt="%.17g")
EOF
sepahrs run still.csv -o estimate.csv
tail -1 estimate.csv
sepahrs evaluate still.csv

step "the installed C runtime builds and its example runs"
runtime_c=$(python -c 'import sepahrs.runtime, pathlib; print(pathlib.Path(sepahrs.runtime.__file__).parent / "c")')
make -s -j2 -C "$runtime_c" BUILD="$work/c" >/dev/null
"$work/c/example" | tail -1
echo "ok: packaging"
