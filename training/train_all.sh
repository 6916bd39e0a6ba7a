#!/usr/bin/env bash
# Reproduces the committed policies: builds the Python binding into the training venv, then trains,
# evaluates and exports walk_to, push_to and climb_onto in turn (training/train.py with its per-skill
# defaults, seed 0), writing policies/<skill>.onnx and policies/<skill>.json.
#
#   bash training/train_all.sh [skill ...]          (default: all three)
#
# Environment: ARBORNAV_TRAIN_VENV  the venv (default ${ARBORNAV_CACHE:-~/.cache/arbornav}/train-venv; created
#                                   from training/requirements.txt when missing, ~3 GB with torch's CUDA libs)
#              ARBORNAV_POLICY_OUT  output folder (default policies)
#              CARGO_TARGET_DIR     cargo's target folder for the binding (default ${ARBORNAV_CACHE}/py-target)
# Logs go to ${ARBORNAV_CACHE}/train-logs/<skill>.log as well as to the terminal.
set -euo pipefail
cd "$(dirname "$0")/.."
cache="${ARBORNAV_CACHE:-$HOME/.cache/arbornav}"
venv="${ARBORNAV_TRAIN_VENV:-$cache/train-venv}"
out="${ARBORNAV_POLICY_OUT:-policies}"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$cache/py-target}"
skills=("$@")
[[ ${#skills[@]} -gt 0 ]] || skills=(walk_to push_to climb_onto)

if [[ ! -x "$venv/bin/python" ]]; then
  echo "train_all: creating $venv from training/requirements.txt" >&2
  python3.11 -m venv "$venv" 2>/dev/null || python3 -m venv "$venv"
  "$venv/bin/python" -m pip install --disable-pip-version-check --no-input -r training/requirements.txt
fi

# The simulator sources the binding is built from (recorded in each sidecar).
rev="$(git rev-parse --short=12 HEAD 2>/dev/null || echo unknown)"
if [[ -n "$(git status --porcelain -- crates/arbornav-core/src crates/arbornav-sim/src crates/arbornav-skills/src crates/arbornav-py/src 2>/dev/null)" ]]; then
  rev="$rev with uncommitted simulator changes"
fi
export ARBORNAV_SOURCE_REVISION="$rev"

wheels="$(mktemp -d "${TMPDIR:-/tmp}/arbornav-py-wheel.XXXXXX")"
trap 'rm -rf "$wheels"' EXIT
"$venv/bin/maturin" build --release -m crates/arbornav-py/Cargo.toml -i "$venv/bin/python" -o "$wheels"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps --force-reinstall "$wheels"/arbornav-*.whl

mkdir -p "$cache/train-logs"
for skill in "${skills[@]}"; do
  echo "=== train $skill ($(date -u +%H:%M:%S))"
  "$venv/bin/python" training/train.py --skill "$skill" --seed 0 --out "$out" 2>&1 | tee "$cache/train-logs/$skill.log"
done
