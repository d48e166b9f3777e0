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
# In the release profile: the binaries the tests run are the ones the main job and the CI gate
# run, and CI builds the workspace once (docs/ci.md).
cargo test --workspace --release "$@"
