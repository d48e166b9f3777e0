#!/usr/bin/env bash
# Where a structure's trace time goes, in instructions and simulated cache misses per ray (valgrind's
# cachegrind; repeatable whatever else the machine is doing), split by source file: traversal
# (the structure's own code), triangle tests (kernel.rs and the SIMD leaf code) and the rest,
# divided by the per-ray counters into instructions per node step and per triangle test.
#
#   bash scripts/breakdown.sh SCENE SPEC RAYS COUNT     e.g.  ../shared/scenes/stanford_bunny.obj kdtree primary 5000
#
# The trace is run once and twice under cachegrind and the two profiles are subtracted, so build
# and ray generation cancel out. The binary is built without -C target-cpu=native (valgrind
# cannot run AVX-512). D1 misses are for cachegrind's simulated 48 KiB L1 data cache (its last
# level is the host's 480 MiB L3, which nothing misses here).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
if [ "$#" -ne 4 ]; then
    echo "usage: bash scripts/breakdown.sh SCENE SPEC primary|shadow|diffuse|random COUNT" >&2
    exit 2
fi
command -v valgrind > /dev/null || { echo "valgrind is not installed (apt-get install valgrind)" >&2; exit 2; }
cargo build --release -q -p accel-bench --example trace_profile
out=target/breakdown
mkdir -p "$out"
for r in 1 2; do
    valgrind --tool=cachegrind --cache-sim=yes --cachegrind-out-file="$out/cg.$r" \
        ./target/release/examples/trace_profile "$1" "$2" "$3" "$4" "$r" > "$out/stdout.$r" 2> "$out/log.$r"
done
python3 - "$out" "$4" << 'EOF'
import collections, re, sys
out, count = sys.argv[1], int(sys.argv[2])

def load(path):
    """Events per (file, function symbol, line) of a cachegrind output file."""
    events, fl, fn, acc = None, None, None, {}
    for line in open(path):
        if line.startswith("events:"):
            events = line.split()[1:]
        elif line.startswith("fl="):
            fl = line[3:].strip()
        elif line.startswith("fn="):
            fn = line[3:].strip()
        elif line[:1].isdigit() and fn:
            p = line.split()
            a = acc.setdefault((fl, fn, int(p[0])), [0] * len(events))
            for i, x in enumerate(p[1:]):
                a[i] += int(x)
    return events, acc

ev, one = load(f"{out}/cg.1")
_, two = load(f"{out}/cg.2")
ir, d1 = ev.index("Ir"), ev.index("D1mr")
zero = [0] * len(ev)
# The trace alone: the second profile traced the rays once more than the first.
diff = {k: [y - x for x, y in zip(one.get(k, zero), two.get(k, zero))] for k in set(one) | set(two)}

def kernel_fn(sym):
    return "Kernel>::" in sym or "plane_hit" in sym or "wt_" in sym

def kernel_code(fl, sym):
    """The kernels' functions, and kernel.rs and glam's Vec4 (the 4-wide first stage) inlined."""
    return kernel_fn(sym) or fl.endswith("/kernel.rs") or fl.endswith("/vec4.rs") or fl.endswith("/bvec4a.rs")

# Triangle tests: kernel code; traversal: everything else inside the batch entry points (the
# structure's loop, leaf fetch included). Allocation and copying by the harness around the trace
# are left out.
groups = {"traversal": [0, 0], "triangle tests": [0, 0]}
for (fl, sym, _), d in diff.items():
    if kernel_fn(sym) or ("_batch" in sym and kernel_code(fl, sym)):
        g = "triangle tests"
    elif "_batch" in sym:
        g = "traversal"
    else:
        continue
    groups[g][0] += d[ir]
    groups[g][1] += d[d1]
stdout = open(f"{out}/stdout.1").read()
m = re.search(r"nodes ([\d.]+), leaves ([\d.]+), prims ([\d.]+)", stdout)
nodes, leaves, prims = (float(x) for x in m.groups())
print(stdout.strip())
tot_ir = sum(g[0] for g in groups.values()) / count
tot_d1 = sum(g[1] for g in groups.values()) / count
print(f"instructions per ray: {tot_ir:.0f}; D1 read misses per ray: {tot_d1:.2f}")
for g, (i, m1) in groups.items():
    print(f"  {g:15} {i / count:8.0f} instr/ray  {m1 / count:6.2f} D1 misses/ray")
t, k = groups["traversal"][0] / count, groups["triangle tests"][0] / count
if nodes + leaves > 0:
    print(f"  per node visit (inner or leaf): {t / (nodes + leaves):.1f} instructions")
if prims > 0:
    print(f"  per triangle test: {k / prims:.1f} instructions")

# Finer: each line of the project's own sources is given to the function it lies in (the nearest
# `fn` line above it), and the functions to phases. Lines of library code inlined into the trace
# (glam, core) cannot be placed this way and are shown as such.
PHASES = {
    "setup": {"ray_ctx", "root_interval", "clip_box", "direction_signs", "half_width", "prepare",
              "ray_reach", "slack_for_reach", "clip_slabs", "is_well_formed", "traced", "none",
              "intersect", "occluded", "intersect_batch", "occluded_batch", "new"},
    "node steps": {"step", "step_within", "margin", "node_margin", "min_or", "max_or", "descend",
                   "view", "prefetch", "prefetch_index", "is_leaf", "axis", "split", "right",
                   "count", "index", "push"},
    "leaf fetch, stack": {"pack_lanes", "leaf_closest", "leaf_any", "pack_candidates",
                          "test_closest", "pop", "closest_iterative", "any_stack", "tri", "lanes",
                          "triangle", "hit", "seen"},
}

def fn_of_lines(path):
    out, cur = [], None
    try:
        for line in open(path):
            m = re.match(r"\s*(?:pub(?:\([a-z]+\))?\s+)?(?:const\s+)?fn\s+([a-z_0-9]+)", line)
            if m:
                cur = m.group(1)
            out.append(cur)
    except OSError:
        pass
    return out

fns, phase = {}, collections.Counter()
for (fl, sym, ln), d in diff.items():
    if not ("_batch" in sym or kernel_fn(sym)):
        continue
    d = d[ir]
    if kernel_fn(sym) or fl.endswith("/vec4.rs") or fl.endswith("/bvec4a.rs"):
        phase["triangle tests"] += d
        continue
    if ln == 0:
        phase["unattributed (no line)"] += d
        continue
    if "/crates/accel-core/" not in fl:
        phase["inlined library code (glam, core)"] += d
        continue
    if fl not in fns:
        fns[fl] = fn_of_lines(fl)
    f = fns[fl][ln - 1] if 0 < ln <= len(fns[fl]) else None
    if fl.endswith("/kernel.rs") and f != "prepare":
        phase["triangle tests"] += d
        continue
    for name, members in PHASES.items():
        if f in members:
            phase[name] += d
            break
    else:
        phase[f"other ({f})"] += d
print("  by phase (instructions per ray):")
for name, v in sorted(phase.items(), key=lambda x: -x[1]):
    if v / count >= 1:
        print(f"    {name:36} {v / count:8.0f}")
EOF
