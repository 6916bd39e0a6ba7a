#!/usr/bin/env bash
# The Python package's check, for .ci/run (after the main test command): builds the one wheel of
# crates/arbornav-py (the `arbornav` package: planner, backends, benchmark, recordings, and arbornav.training)
# with pip from the repository path, then
#   1. training/smoke_test.py: every skill's training environment stepped from Python (CI does not train);
#   2. the pytest suite crates/arbornav-py/tests (protocol, backends without network, failures, wrong types,
#      benchmark records);
#   3. examples/python/custom_env.py (a pure-Python world solved by the offline backend) and
#      examples/python/sim_env.py, and the official Python `mcap` reader (scripts/check-mcap.sh) on the
#      custom example's recording;
#   4. mypy --strict on examples/python against the package's stubs.
#
#   bash scripts/ci-py.sh
#
# The venv (crates/arbornav-py/requirements-ci.txt, pinned: maturin, numpy, pytest, mypy, pandas) lives in
# ${ARBORNAV_CACHE:-$HOME/.cache/arbornav}/py-venv and is rebuilt whenever that file changes; the cargo
# target directory defaults to ${ARBORNAV_CACHE}/py-target so that a second run is incremental (set
# CARGO_TARGET_DIR to override). Needs python3 (>= 3.11) with the venv module, and PyPI once.
set -euo pipefail
cd "$(dirname "$0")/.."
printf '\n=== %s (%s)\n' "python package: pip install, smoke test, pytest, examples, mcap reader, mypy" "$(date -u +%H:%M:%S)"

cache="${ARBORNAV_CACHE:-$HOME/.cache/arbornav}"
venv="$cache/py-venv"
req="crates/arbornav-py/requirements-ci.txt"
stamp="$venv/.requirements"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$cache/py-target}"
pip=("$venv/bin/python" -m pip --disable-pip-version-check --no-input)

if ! { [[ -x "$venv/bin/python" ]] && [[ -f "$stamp" ]] && cmp -s "$req" "$stamp" \
    && "$venv/bin/python" -c 'import numpy, pytest, mypy' 2>/dev/null && [[ -x "$venv/bin/maturin" ]]; }; then
  echo "ci-py: creating $venv" >&2
  mkdir -p "$cache"
  rm -rf "$venv"
  python3 -m venv "$venv"
  "${pip[@]}" install --quiet -r "$req"
  cp "$req" "$stamp"
fi
"$venv/bin/python" -c 'import sys; assert sys.version_info >= (3, 11), sys.version' \
  || { echo "ci-py: python >= 3.11 needed (abi3-py311 wheel)" >&2; exit 1; }

# The wheel, built by pip from the repository path with the venv's pinned maturin (no build isolation:
# nothing fetched at build time). The binding has its own Cargo.lock (it is outside the root workspace);
# not --locked, so that a dependency the crates add later is resolved here instead of failing CI.
start=$SECONDS
PATH="$venv/bin:$PATH" "${pip[@]}" install --quiet --no-build-isolation --no-deps --force-reinstall \
  ./crates/arbornav-py
echo "ci-py: wheel built and installed in $((SECONDS - start)) s" >&2

"$venv/bin/python" training/smoke_test.py

out="$(mktemp -d "${TMPDIR:-/tmp}/arbornav-py-ci.XXXXXX")"
trap 'rm -rf "$out"' EXIT
# From outside the repository, so that the installed package is what is tested.
(cd "$out" && "$venv/bin/python" -m pytest -q -p no:cacheprovider "$OLDPWD/crates/arbornav-py/tests")

"$venv/bin/python" examples/python/custom_env.py --record "$out/dock.mcap"
"$venv/bin/python" examples/python/sim_env.py --scenario S4 --record "$out/S4.mcap"
bash scripts/check-mcap.sh "$out/dock.mcap"
bash scripts/check-mcap.sh "$out/S4.mcap"

"$venv/bin/python" -m mypy --strict --no-incremental examples/python
