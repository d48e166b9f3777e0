#!/usr/bin/env bash
# The measurements behind docs/structures-compared.md's tables (issue #6): every 3-D structure of the
# notes beside the kd-tree and Embree, in one run per matrix (ratios to Embree measured
# interleaved in the same run), then the report (summary.md with counters, SVG plots).
#   1. bunny, sponza, conference: diffuse and shadow rays (the performance table);
#   2. "skip what a scene doesn't need": the teapot in a stadium at ratio 10..10000, one interior
#      and one scanned mesh, primary and diffuse rays (cells / nodes / tests spent per ray).
# Scene folder: $ACCEL_SCENES or ../shared/scenes. Outputs under reports/structures/.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
if [ -f "$HOME/.cargo/env" ]; then
    # shellcheck disable=SC1091
    . "$HOME/.cargo/env"
fi
scenes="${ACCEL_SCENES:-$root/../shared/scenes}"
if [ ! -d "$scenes" ]; then
    echo "compare-structures: scene folder $scenes not found (set ACCEL_SCENES)" >&2
    exit 2
fi
bash scripts/setup.sh
cargo build --release -p accel-bench
B=./target/release/accel-bench
out=reports/structures
mkdir -p "$out/perf" "$out/skip"
count="${COUNT:-20000}"
$B run --out "$out/perf/results.json" --count "$count" --repeats 3 \
    --scene "$scenes/stanford_bunny.obj" "$scenes/sponza_dabrovic.obj" "$scenes/conference.obj" \
    --accel kdtree grid rgrid octree --rays diffuse shadow
$B report --results "$out/perf/results.json" --out "$out/perf"
$B run --out "$out/skip/results.json" --count "$count" --repeats 3 \
    --scene stadium:ratio=10,tris=10000,seed=1 stadium:ratio=100,tris=10000,seed=1 \
    stadium:ratio=1000,tris=10000,seed=1 stadium:ratio=10000,tris=10000,seed=1 \
    "$scenes/stadium_teapot.obj" "$scenes/sponza_dabrovic.obj" "$scenes/stanford_bunny.obj" \
    --accel kdtree grid rgrid octree --rays primary diffuse
$B report --results "$out/skip/results.json" --out "$out/skip"
