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
# run, and CI builds the workspace once (docs/ci.md). With cargo-nextest (on this project's
# machines) every test of every crate runs in one pool of threads, so one crate's slowest test
# does not keep a core idle before the next crate's tests start; nextest leaves out doc tests,
# run after it. Arguments go to `cargo nextest run` (or to `cargo test` without nextest), e.g. a
# test name filter.
if cargo nextest --version > /dev/null 2>&1; then
    cargo nextest run --workspace --release --no-fail-fast --cargo-quiet "$@"
    cargo test --workspace --release --doc --quiet
else
    cargo test --workspace --release "$@"
fi
