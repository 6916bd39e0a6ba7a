#!/usr/bin/env bash
# Fuzzes arbornav's readers of untrusted input with cargo-fuzz (libFuzzer), each target for a bounded time:
#
#   scripts/fuzz.sh [SECONDS] [TARGET...]     # default: 600 s each, every target, one after the other
#
# Targets (fuzz/src/lib.rs says what each feeds its input to):
#   scenario         scenario TOML files: parse, validate, describe, build the world
#   llm_answer       answer texts: extract the JSON, validate against every role's schema, count tokens
#   planner_answers  whole episodes planned on fuzzed answers (the planner's checks, tree edits, events)
#   mcap_reader      recordings: read_episode_bytes, timeline, replay pairs, read_messages
#
# Needs a nightly toolchain (`rustup toolchain install nightly`) and cargo-fuzz (`cargo install cargo-fuzz`).
# Not part of `cargo test --workspace` nor of .ci/run. The corpora grow in fuzz/corpus/TARGET (seeded from
# the offline backend's answers, the built-in scenarios and recordings of offline episodes on first use),
# logs go to fuzz/logs/TARGET.log, and a crashing input to fuzz/artifacts/TARGET/: keep it as a regression
# test in the crate that failed (e.g. crates/arbornav-record/tests/fuzz_regressions.rs) and fix the cause.
# Exits 1 if any target found a crash, a timeout or a memory blow-up.
set -euo pipefail
cd "$(dirname "$0")/../fuzz"
seconds="${1:-600}"
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  targets=(scenario llm_answer planner_answers mcap_reader)
fi
cargo +nightly fuzz --version >/dev/null 2>&1 || {
  echo "needs cargo-fuzz on a nightly toolchain: rustup toolchain install nightly && cargo install cargo-fuzz" >&2
  exit 2
}
# No sanitizer: the workspace forbids unsafe code, so AddressSanitizer would find nothing that a panic or
# libFuzzer's own limits do not; without it the targets run several times faster. Debug assertions stay on.
flags=(-s none -O -a)
nice -n 10 cargo +nightly fuzz build "${flags[@]}"
bin=target/x86_64-unknown-linux-gnu/release
if [ ! -d corpus/scenario ]; then
  ARBORNAV_FUZZ_WRITE_SEEDS="$PWD/corpus" "$bin/scenario" -runs=0
fi
mkdir -p logs
failed=0
for t in "${targets[@]}"; do
  case "$t" in
    scenario) dict=dict/scenario.dict ;;
    llm_answer | planner_answers) dict=dict/answers.dict ;;
    *) dict="" ;;
  esac
  mkdir -p "corpus/$t" "artifacts/$t"
  echo "=== $t: ${seconds} s ($(date -u +%H:%M:%S))"
  set +e
  nice -n 10 "$bin/$t" "corpus/$t" ${dict:+-dict=$dict} -max_total_time="$seconds" -timeout=30 \
    -rss_limit_mb=4096 -print_final_stats=1 -artifact_prefix="artifacts/$t/" >"logs/$t.log" 2>&1
  rc=$?
  set -e
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "logs/$t.log" | grep -o '[0-9]*$' || echo "?")
  cov=$(grep -o 'cov: [0-9]*' "logs/$t.log" | tail -1 || true)
  echo "$t: exit $rc, $runs executions, $cov, corpus $(find "corpus/$t" -type f | wc -l) files"
  if [ "$rc" -ne 0 ]; then
    failed=1
    echo "$t FOUND A PROBLEM: see logs/$t.log and artifacts/$t/" >&2
    tail -n 40 "logs/$t.log" >&2
  fi
done
exit "$failed"
