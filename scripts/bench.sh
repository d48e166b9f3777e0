#!/usr/bin/env bash
# The main job: set-up if needed, build the harness, then the default benchmark-and-validation run
# over the scenes shipped in bench-scenes/. Results: reports/results.json; plots (SVG), heatmaps (PNG),
# summary.md and index.html drawn from it into reports/.
# Extra arguments go to `accel-bench run`.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
if [ -f "$HOME/.cargo/env" ]; then
    # shellcheck disable=SC1091
    . "$HOME/.cargo/env"
fi
bash scripts/setup.sh
cargo build --release -p accel-bench
./target/release/accel-bench run --suite default --out reports/results.json "$@"
./target/release/accel-bench report --results reports/results.json --out reports
