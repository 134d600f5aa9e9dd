#!/usr/bin/env bash
# Builds loadopt_ros/_native (the compiled IK, native/) with cmake against the venv's pinocchio
# (the pin wheel's cmeel prefix), Eigen (cmeel-eigen) and pybind11, and installs it into
# loadopt_ros/. Called by scripts/bootstrap.sh; usage: build_native.sh VENV_PYTHON BUILD_DIR.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VPY="$1"
BUILD="$2"
say() { printf '[bootstrap] %s\n' "$*"; }
CMEEL="$("$VPY" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/cmeel.prefix"
PYBIND="$("$VPY" -m pybind11 --cmakedir)"
say "building the compiled IK loadopt_ros._native (native/) with cmake"
t0=$(date +%s)
rm -rf "$BUILD" "$ROOT"/loadopt_ros/_native.*.so
mkdir -p "$BUILD"
cmake -S "$ROOT/native" -B "$BUILD" -DCMAKE_PREFIX_PATH="$CMEEL" -Dpybind11_DIR="$PYBIND" \
  -DPython3_EXECUTABLE="$VPY" -DCMAKE_BUILD_TYPE=Release > "$BUILD.log" 2>&1 \
  || { tail -30 "$BUILD.log" >&2; echo "[bootstrap] configure of native/ failed" >&2; exit 1; }
cmake --build "$BUILD" -j"$(nproc)" >> "$BUILD.log" 2>&1 \
  || { tail -30 "$BUILD.log" >&2; echo "[bootstrap] build of native/ failed" >&2; exit 1; }
cmake --install "$BUILD" >> "$BUILD.log" 2>&1 \
  || { tail -20 "$BUILD.log" >&2; echo "[bootstrap] install of native/ failed" >&2; exit 1; }
"$VPY" - <<'PY' || exit 1
import sys
from loadopt_ros import _native_ik as n
sys.exit(0 if n.available() else "loadopt_ros._native does not import: " + n.native_error())
PY
say "loadopt_ros._native built in $(( $(date +%s) - t0 )) s"
