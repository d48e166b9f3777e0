#!/usr/bin/env bash
# The test command: set-up if needed (system packages, Embree 4), then the whole test suite.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
if [ -f "$HOME/.cargo/env" ]; then
    # shellcheck disable=SC1091
    . "$HOME/.cargo/env"
fi
bash scripts/setup.sh
cargo test --workspace "$@"
# The fuzzer's mutation test: accel-core built with its deliberately broken kd-tree traversal.
cargo test -p accel-bench --features mutants --test fuzz_mutant "$@"
