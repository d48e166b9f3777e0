#!/usr/bin/env bash
# Where a structure's trace time goes, in instructions and simulated cache misses per ray (valgrind's
# callgrind with its cache simulation; repeatable whatever else the machine is doing), split by
# source: triangle tests (kernel.rs and the 4-wide leaf code), the structure's traversal (the rest of
# accel-core's code and the library code inlined into it) and the harness around it (the batch
# loop's allocation and copies), divided by the per-ray counters into instructions per node step
# and per triangle test.
#
#   bash scripts/breakdown.sh SCENE SPEC RAYS COUNT     e.g.  ../shared/scenes/stanford_bunny.obj kdtree primary 5000
#
# Collection is switched on only inside the trace (`--toggle-collect`, as scripts/profile.sh
# does), so build and ray generation are not counted and the total is profile.sh's count for the
# same arguments (scripts/tests/breakdown-test.sh checks that); the script also checks that the
# groups add up to callgrind's total. The binary is built without -C target-cpu=native (valgrind
# cannot run AVX-512). D1 misses are for the simulated L1 data cache callgrind reads off the host
# (48 KiB here; its last level is the host's L3, which nothing misses here).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
if [ "$#" -ne 4 ]; then
    echo "usage: bash scripts/breakdown.sh SCENE SPEC primary|shadow|diffuse|random COUNT" >&2
    exit 2
fi
command -v valgrind > /dev/null || { echo "valgrind is not installed (apt-get install valgrind)" >&2; exit 2; }
cargo build --release -q --workspace --example trace_profile
target="${CARGO_TARGET_DIR:-$root/target}"
out="$target/breakdown"
mkdir -p "$out"
valgrind --tool=callgrind --cache-sim=yes --compress-strings=no --compress-pos=no \
    --callgrind-out-file="$out/callgrind.out" --toggle-collect='*trace_all*' \
    "$target/release/examples/trace_profile" "$1" "$2" "$3" "$4" 1 > "$out/stdout" 2> "$out/log"
python3 - "$out" "$4" << 'EOF'
import collections, re, sys
out, count = sys.argv[1], int(sys.argv[2])

def load(path):
    """Self cost per (source file, function symbol, line) of a callgrind output file written with
    --compress-strings=no --compress-pos=no, and the file's totals. A call's cost line (after
    `calls=`) is the callee's inclusive cost, already counted in the callee: it is skipped. `fi=`
    and `fe=` switch the source file for inlined code inside the current function."""
    events, fl, cur, fn, acc, totals, skip = None, None, None, None, {}, None, False
    for line in open(path):
        line = line.rstrip("\n")
        if skip:
            skip = False
            continue
        if line.startswith("events:"):
            events = line.split()[1:]
        elif line.startswith("fl="):
            fl = cur = line[3:]
        elif line.startswith(("fi=", "fe=")):
            cur = line[3:]
        elif line.startswith("fn="):
            fn, cur = line[3:], fl
        elif line.startswith("calls="):
            skip = True
        elif line.startswith("totals:"):
            totals = [int(x) for x in line.split()[1:]]
        elif line[:1].isdigit() and fn:
            p = line.split()
            a = acc.setdefault((cur, fn, int(p[0])), [0] * len(events))
            for i, x in enumerate(p[1:]):
                a[i] += int(x)
    return events, acc, totals

ev, diff, totals = load(f"{out}/callgrind.out")
ir, d1 = ev.index("Ir"), ev.index("D1mr")
if totals is None or sum(d[ir] for d in diff.values()) != totals[ir]:
    sys.exit(f"breakdown: the per-line costs add up to {sum(d[ir] for d in diff.values())}, "
             f"callgrind's total is {totals and totals[ir]}: the profile was not read right")

def kernel_fn(sym):
    return "Kernel>::" in sym or "plane_hit" in sym or "wt_" in sym

def kernel_code(fl, sym):
    """The kernels' functions, and kernel.rs and glam's Vec4 (the 4-wide first stage) inlined."""
    return kernel_fn(sym) or fl.endswith("/kernel.rs") or fl.endswith("/vec4.rs") or fl.endswith("/bvec4a.rs")

def structure_code(fl, sym):
    """accel-core's code and what is inlined into its functions (the traversal and leaf loop)."""
    return "/crates/accel-core/" in fl or "accel_core" in sym

# Triangle tests: kernel code; traversal: the rest of the structure's code (leaf fetch included);
# harness: what trace_all does around the structure's batch call (the answer vectors, the count)
# and the allocator. Everything callgrind collected falls into one of the three.
groups = {"traversal": [0, 0], "triangle tests": [0, 0], "harness": [0, 0]}
for (fl, sym, _), d in diff.items():
    if kernel_code(fl, sym):
        g = "triangle tests"
    elif structure_code(fl, sym):
        g = "traversal"
    else:
        g = "harness"
    groups[g][0] += d[ir]
    groups[g][1] += d[d1]
stdout = open(f"{out}/stdout").read()
m = re.search(r"nodes ([\d.]+), leaves ([\d.]+), prims ([\d.]+)", stdout)
nodes, leaves, prims = (float(x) for x in m.groups())
print(stdout.strip())
total = sum(g[0] for g in groups.values())
tot_d1 = sum(g[1] for g in groups.values()) / count
print(f"instructions in the trace: {total} ({total // count} per ray)")
print(f"instructions per ray: {total / count:.0f}; D1 read misses per ray: {tot_d1:.2f}")
for g, (i, m1) in groups.items():
    print(f"  {g:15} {i / count:8.0f} instr/ray  {m1 / count:6.2f} D1 misses/ray")
t, k = groups["traversal"][0] / count, groups["triangle tests"][0] / count
if nodes + leaves > 0:
    print(f"  per node visit (inner or leaf): {t / (nodes + leaves):.1f} instructions")
if prims > 0:
    print(f"  per triangle test: {k / prims:.1f} instructions")

# Finer: each line of accel-core's sources is given to the function it lies in (the nearest `fn`
# line above it), and the functions to phases. Lines of library code inlined into the structure
# (glam, core) cannot be placed this way and are shown as such; the harness's lines are one row.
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
    if not (structure_code(fl, sym) or kernel_fn(sym)):
        phase["harness (answers, allocator)"] += d[ir]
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
