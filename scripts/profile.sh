#!/usr/bin/env bash
# Instruction counts of one structure's trace alone (build and ray generation excluded), with
# valgrind's callgrind: repeatable whatever else the machine is doing. The binary is built without
# -C target-cpu=native (valgrind cannot run AVX-512).
#
#   bash scripts/profile.sh SCENE SPEC RAYS COUNT      e.g.  ../shared/scenes/stanford_bunny.obj kdtree primary 5000
#
# Prints the counters per ray, the instructions per ray, and the top functions; the full profile
# is left in target/callgrind.out for callgrind_annotate.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
if [ "$#" -ne 4 ]; then
    echo "usage: bash scripts/profile.sh SCENE SPEC primary|shadow|diffuse|random COUNT" >&2
    exit 2
fi
command -v valgrind > /dev/null || { echo "valgrind is not installed (apt-get install valgrind)" >&2; exit 2; }
# --workspace: the features the tests and the other scripts build with, so nothing is rebuilt.
cargo build --release -q --workspace --example trace_profile
target="${CARGO_TARGET_DIR:-$root/target}"
out="$target/callgrind.out"
# The binary by the same absolute path as breakdown.sh: the path a binary is started by moves
# its count by a few instructions (docs/benchmarks-and-profiling.md).
valgrind --tool=callgrind --callgrind-out-file="$out" --toggle-collect='*trace_all*' \
    "$target/release/examples/trace_profile" "$1" "$2" "$3" "$4" 1 2> "$target/callgrind.log"
total=$(grep -E "Collected :" "$target/callgrind.log" | awk '{print $NF}')
echo "instructions in the trace: $total ($(( total / $4 )) per ray)"
callgrind_annotate "$out" 2> /dev/null | sed -n '/file:function/,$p' | awk 'NR <= 12'
