#!/usr/bin/env bash
# Rewrites the benchmark tables in README.md (perfect controller) and docs/robot.md (physics executor) from
# a fresh run of the benchmark, in one command. The same tests, without ARBORNAV_UPDATE_TABLES, are part
# of `cargo test --workspace` and fail when a document's table is not what the benchmark prints today
# (crates/arbornav/tests/doc_tables.rs).
#
#   scripts/update-tables.sh        # both tables (debug build, as the tests: about 15 s after the build)
#
# Then look at `git diff README.md docs/robot.md` and say in the commit why the numbers moved; prose next
# to the tables that quotes numbers is not rewritten.
set -euo pipefail
cd "$(dirname "$0")/.."
ARBORNAV_UPDATE_TABLES=1 cargo test -p arbornav --test doc_tables -- --test-threads=1 --nocapture
git --no-pager diff --stat -- README.md docs/robot.md
