#!/usr/bin/env bash
# The Python binding's check, for .ci/run (after the main test command): CI does not train, but it builds
# crates/arbornav-py with maturin and steps every skill's environment from Python (training/smoke_test.py).
#
#   bash scripts/ci-py.sh
#
# The venv (maturin + numpy only, training/requirements-ci.txt) lives in
# ${ARBORNAV_CACHE:-$HOME/.cache/arbornav}/py-venv and is rebuilt whenever that file changes; the cargo target
# directory defaults to ${ARBORNAV_CACHE}/py-target so that a second run is incremental (set CARGO_TARGET_DIR
# to override). Needs python3 (>= 3.11) with the venv module, and PyPI once.
set -euo pipefail
cd "$(dirname "$0")/.."
printf '\n=== %s (%s)\n' "python binding: maturin build, every skill stepped from Python" "$(date -u +%H:%M:%S)"

cache="${ARBORNAV_CACHE:-$HOME/.cache/arbornav}"
venv="$cache/py-venv"
req="training/requirements-ci.txt"
stamp="$venv/.requirements"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$cache/py-target}"

if ! { [[ -x "$venv/bin/python" ]] && [[ -f "$stamp" ]] && cmp -s "$req" "$stamp" \
    && "$venv/bin/python" -c 'import numpy' 2>/dev/null && [[ -x "$venv/bin/maturin" ]]; }; then
  echo "ci-py: creating $venv" >&2
  mkdir -p "$cache"
  rm -rf "$venv"
  python3 -m venv "$venv"
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-input -r "$req"
  cp "$req" "$stamp"
fi
"$venv/bin/python" -c 'import sys; assert sys.version_info >= (3, 11), sys.version' \
  || { echo "ci-py: python >= 3.11 needed (abi3-py311 wheel)" >&2; exit 1; }

wheels="$(mktemp -d "${TMPDIR:-/tmp}/arbornav-py-wheel.XXXXXX")"
trap 'rm -rf "$wheels"' EXIT
# The binding has its own Cargo.lock (it is outside the root workspace); not --locked, so that a dependency
# the simulator crates add later is resolved here instead of failing CI (cargo keeps the pinned versions).
"$venv/bin/maturin" build --release --quiet -m crates/arbornav-py/Cargo.toml \
  -i "$venv/bin/python" -o "$wheels"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-input --no-deps --force-reinstall \
  "$wheels"/arbornav_py-*.whl
"$venv/bin/python" training/smoke_test.py
