#!/usr/bin/env bash
# Runs scripts/check_mcap.py, the independent MCAP checker, in its own virtual environment.
#
#   bash scripts/check-mcap.sh --setup                 create/refresh the venv and exit
#   bash scripts/check-mcap.sh FILE.mcap [options]     check a recording (see check_mcap.py --help)
#
# The venv lives in ${ARBORNAV_CACHE:-$HOME/.cache/arbornav}/mcap-venv and is (re)built whenever
# scripts/requirements-mcap.txt changes. Needs python3 with the venv module and access to PyPI once.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
cache="${ARBORNAV_CACHE:-$HOME/.cache/arbornav}"
venv="$cache/mcap-venv"
req="$here/requirements-mcap.txt"
stamp="$venv/.requirements"

setup() {
  if [[ -x "$venv/bin/python" ]] && [[ -f "$stamp" ]] && cmp -s "$req" "$stamp" \
    && "$venv/bin/python" -c 'import mcap, mcap_protobuf' 2>/dev/null; then
    return 0
  fi
  echo "check-mcap: creating $venv" >&2
  mkdir -p "$cache"
  rm -rf "$venv"
  python3 -m venv "$venv"
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-input -r "$req"
  "$venv/bin/python" -c 'import mcap, mcap_protobuf' 
  cp "$req" "$stamp"
  echo "check-mcap: ready ($("$venv/bin/python" -c 'import mcap; print("mcap", mcap.__version__)'))" >&2
}

if [[ "${1:-}" == "--setup" ]]; then
  setup
  exit 0
fi
setup
exec "$venv/bin/python" "$here/check_mcap.py" "$@"
