#!/usr/bin/env bash
# The LLM crate's real-server checks, for .ci/run (after the main test command):
#   1. start the local llama.cpp server (scripts/local-llm.sh; installs and caches on first use),
#   2. run the live integration tests (structured output, usage counts, fallback path),
#   3. record a cassette from the real server,
#   4. stop the server, replay the cassette offline and compare with the live answers,
#   5. grep every file the tests wrote for the (fake) API key.
# The server is stopped on every exit path.
#
# Usage: bash scripts/ci-llm.sh [after-tests]   (both forms do the whole check; a server already started
# by `scripts/local-llm.sh start` on the same port is reused, and stopped before the replay.)
set -euo pipefail
cd "$(dirname "$0")/.."
case "${1:-after-tests}" in
    after-tests) ;;
    *) echo "usage: $0 [after-tests]" >&2; exit 2 ;;
esac

export ARBORNAV_LLM_PORT="${ARBORNAV_LLM_PORT:-8089}"
ARTIFACTS="${ARBORNAV_LLM_ARTIFACTS:-$(mktemp -d "${TMPDIR:-/tmp}/arbornav-llm-ci.XXXXXX")}"
export ARBORNAV_LLM_ARTIFACTS="$ARTIFACTS"
mkdir -p "$ARTIFACTS"
# A fake key: it is sent to the local server (which ignores it) and must appear in no file.
export OPENAI_API_KEY="sk-test-arbornav-ci-$(date +%s)-$$"
CACHE="${ARBORNAV_CACHE:-$HOME/.cache/arbornav}"
SERVER_LOG="$CACHE/llm-server.$ARBORNAV_LLM_PORT.log"

cleanup() { bash scripts/local-llm.sh stop || true; }
trap cleanup EXIT

echo "ci-llm: starting the local server (artifacts in $ARTIFACTS)"
URL="$(bash scripts/local-llm.sh start)"
export ARBORNAV_LOCAL_LLM_URL="$URL"
echo "ci-llm: server at $URL"

cargo test -p arbornav-llm --test local_server -- --ignored --test-threads 1 --nocapture live_ \
    2>&1 | tee "$ARTIFACTS/live-tests.log"

echo "ci-llm: stopping the server before the replay"
bash scripts/local-llm.sh stop
unset ARBORNAV_LOCAL_LLM_URL
cp "$SERVER_LOG" "$ARTIFACTS/server.log" 2>/dev/null || true

cargo test -p arbornav-llm --test local_server -- --ignored --nocapture replay_ \
    2>&1 | tee "$ARTIFACTS/replay-tests.log"

echo "ci-llm: checking that the API key appears in no file the tests wrote"
if grep -rlF -- "$OPENAI_API_KEY" "$ARTIFACTS"; then
    echo "ci-llm: FAILED: the API key leaked into the files above" >&2
    exit 1
fi
echo "ci-llm: $(find "$ARTIFACTS" -type f | wc -l) files checked, no key found"
echo "ci-llm: passed"
