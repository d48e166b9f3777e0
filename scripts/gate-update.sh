#!/usr/bin/env bash
# Accept an intended change: run the ci suite and the instruction counts, print the gate's table
# against the committed baseline, then rewrite ci/baseline.json and ci/instructions.json from them.
# Commit both with the change and quote the table in the commit message.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
if [ -f "$HOME/.cargo/env" ]; then
    # shellcheck disable=SC1091
    . "$HOME/.cargo/env"
fi
bash scripts/setup.sh
# The build CI and the tests use (--workspace with the examples: the same features, no rebuild).
cargo build --release --workspace --bins --examples
./target/release/accel-bench run --suite ci --out reports/ci/results.json
bash scripts/instructions.sh reports/ci/instructions.json
./target/release/accel-bench gate --update --baseline ci/baseline.json \
    --current reports/ci/results.json --policy ci/policy.toml \
    --baseline-instructions ci/instructions.json --current-instructions reports/ci/instructions.json
