#!/usr/bin/env bash
# Regenerates the committed scenario suite byte for byte (docs/scenarios.md, "Generating scenes").
# Usage: scripts/gen-suite.sh [NAME]   (default: standard)
set -euo pipefail
cd "$(dirname "$0")/.."
name="${1:-standard}"
out="assets/suites/$name"
cargo run --release --quiet -- scenario generate --suite "$name" --out "$out"
git status --short -- "$out"
