#!/usr/bin/env bash
# Reproduces the committed policies: builds the Python binding into the training venv, trains, evaluates
# and exports walk_to, push_to and climb_onto in turn (training/train.py with its per-skill defaults) into a
# run folder, then runs the closed-loop check (training/closed_loop.py: the physics benchmark on S1-S4 with
# the new policies, written into their sidecars and into training/README.md) and accepts the run into
# policies/ only if it is at least as good, scene by scene, as the policies it replaces.
#
#   bash training/train_all.sh [skill ...]          (default: all three; skills not trained are taken
#                                                    from policies/ for the closed-loop check)
#
# Environment: ARBORNAV_TRAIN_SEED  training seed (default 0, the committed policies' seed)
#              ARBORNAV_TRAIN_VENV  the venv (default ${ARBORNAV_CACHE:-~/.cache/arbornav}/train-venv; created
#                                   from training/requirements.txt when missing, ~3 GB with torch's CUDA libs)
#              ARBORNAV_TRAIN_RUN   the run folder (default ${ARBORNAV_CACHE}/train-runs/seed-<seed>)
#              ARBORNAV_POLICY_OUT  where an accepted run goes (default policies)
#              ARBORNAV_CLOSED_LOOP_SUITE  also run the full method on this generated suite (1 run; recorded
#                                   in the sidecars and the table, not an acceptance criterion; ~6 min)
#              ARBORNAV_ACCEPT      "never": check only, never copy; "always": copy even if worse (default:
#                                   copy when at least as good)
#              CARGO_TARGET_DIR     cargo's target folder for the binding (default ${ARBORNAV_CACHE}/py-target)
# Logs go to <run folder>/<skill>.log as well as to the terminal.
set -euo pipefail
cd "$(dirname "$0")/.."
cache="${ARBORNAV_CACHE:-$HOME/.cache/arbornav}"
venv="${ARBORNAV_TRAIN_VENV:-$cache/train-venv}"
seed="${ARBORNAV_TRAIN_SEED:-0}"
run="${ARBORNAV_TRAIN_RUN:-$cache/train-runs/seed-$seed}"
out="${ARBORNAV_POLICY_OUT:-policies}"
accept="${ARBORNAV_ACCEPT:-if-better}"
skills=("$@")
[[ ${#skills[@]} -gt 0 ]] || skills=(walk_to push_to climb_onto)

if [[ ! -x "$venv/bin/python" ]]; then
  echo "train_all: creating $venv from training/requirements.txt" >&2
  python3.11 -m venv "$venv" 2>/dev/null || python3 -m venv "$venv"
  "$venv/bin/python" -m pip install --disable-pip-version-check --no-input -r training/requirements.txt
fi

# The simulator sources the binding is built from (recorded in each sidecar, beside the simulator's
# fingerprint).
rev="$(git rev-parse --short=12 HEAD 2>/dev/null || echo unknown)"
if [[ -n "$(git status --porcelain -- crates/arbornav-core/src crates/arbornav-sim/src crates/arbornav-skills/src crates/arbornav-py/src 2>/dev/null)" ]]; then
  rev="$rev with uncommitted simulator changes"
fi
export ARBORNAV_SOURCE_REVISION="$rev"

wheels="$(mktemp -d "${TMPDIR:-/tmp}/arbornav-py-wheel.XXXXXX")"
trap 'rm -rf "$wheels"' EXIT
CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$cache/py-target}" \
  "$venv/bin/maturin" build --release -m crates/arbornav-py/Cargo.toml -i "$venv/bin/python" -o "$wheels"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps --force-reinstall "$wheels"/arbornav-*.whl

mkdir -p "$run"
for skill in "${skills[@]}"; do
  echo "=== train $skill, seed $seed ($(date -u +%H:%M:%S))"
  "$venv/bin/python" training/train.py --skill "$skill" --seed "$seed" --out "$run" 2>&1 | tee "$run/$skill.log"
done

echo "=== closed loop, seed $seed ($(date -u +%H:%M:%S))"
suite=()
[[ -z "${ARBORNAV_CLOSED_LOOP_SUITE:-}" ]] || suite=(--suite "$ARBORNAV_CLOSED_LOOP_SUITE")
"$venv/bin/python" training/closed_loop.py --run "$run" --policies "$out" --accept "$accept" "${suite[@]}"
