#!/usr/bin/env bash
# Instruction counts (valgrind's callgrind) of every structure's build and trace on small
# workloads: tier 2 of the CI regression gate. Counts are repeatable on a busy machine, unlike
# times.
#
#   bash scripts/instructions.sh OUT.json [--quick]
#
# Workloads: every registered structure's default spec plus kdtree:layout=wide and
# kdtree:kernel=mt on bunny_lowres (3-D), quadtree and bruteforce2d on segments2d:n=2000,seed=3
# (2-D); per spec, primary and diffuse rays (closest hit) and shadow rays (any hit), 512 each
# (--quick: primary and shadow only, 128 each). Rays: seed 1, the harness's generator.
#
# One callgrind run per (scene, spec) of examples/gate_workload.rs, with collection switched on
# only inside gate_build and the gate_trace_<kind> functions (--toggle-collect): the build and
# each kind's trace are read as the inclusive counts of those functions from the profile's call
# records, and their sum must equal the profile's total. Each kind after the first is traced by a
# fresh structure built outside the counted functions (ray5d builds lazily while it traces). One
# run per structure rather than per ray kind pays valgrind's start-up, the scene and the ray
# generator once for the three kinds (docs/ci.md). Two runs at a time. The counts are
# deterministic (tests/instructions.rs runs one twice) and, with the release profile's one codegen
# unit per workspace crate, do not move with code a change does not touch (docs/ci.md).
#
# Writes OUT.json atomically (temporary file + mv):
#   {"schema_version": 1, "kind": "instructions", "valgrind": "valgrind-3.19.0", "rustc": "rustc ...",
#    "workloads": [{"scene", "spec", "rays", "count", "build_instructions",
#                   "trace_instructions", "trace_instructions_per_ray"}]}
# The profiles are left in target/instructions/ for callgrind_annotate.
#
# valgrind missing: installed with apt-get when running as root, else exit 2. The binary is
# built without -C target-cpu=native (valgrind cannot run AVX-512).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
if [ -f "$HOME/.cargo/env" ]; then
    # shellcheck disable=SC1091
    . "$HOME/.cargo/env"
fi

usage() {
    echo "usage: bash scripts/instructions.sh OUT.json [--quick]" >&2
    exit 2
}
out=""
count=512
kinds=(primary diffuse shadow)
for a in "$@"; do
    case "$a" in
        --quick)
            count=128
            kinds=(primary shadow)
            ;;
        -*) usage ;;
        *) if [ -z "$out" ]; then out="$a"; else usage; fi ;;
    esac
done
[ -n "$out" ] || usage

if ! command -v valgrind > /dev/null; then
    if [ "$(id -u)" -eq 0 ] && command -v apt-get > /dev/null; then
        echo "instructions: valgrind is not installed; apt-get install -y valgrind" >&2
        if DEBIAN_FRONTEND=noninteractive apt-get update -qq; then
            DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends valgrind ||
                true
        fi
    fi
    if ! command -v valgrind > /dev/null; then
        echo "instructions: valgrind is not installed (as root: apt-get install -y valgrind)" >&2
        exit 2
    fi
fi

# The example is built by the test command (`cargo test --workspace --release`) with the same
# features: --workspace keeps this a no-op after it.
cargo build --release -q --workspace --example gate_workload
target="${CARGO_TARGET_DIR:-$root/target}"
bin="$target/release/examples/gate_workload"

# The runs: scene, spec, ray kinds (comma-separated).
scene3=bunny_lowres
scene2="segments2d:n=2000,seed=3"
kinds_csv="$(IFS=,; echo "${kinds[*]}")"
list=()
for spec in bruteforce kdtree grid rgrid octree ray5d kdtree:layout=wide kdtree:kernel=mt; do
    list+=("$scene3 $spec $kinds_csv")
done
for spec in quadtree bruteforce2d; do
    list+=("$scene2 $spec $kinds_csv")
done

work="$(mktemp -d "$target/instructions.XXXXXX")"
tmp_out="$out.tmp.$$"
cleanup() {
    local p
    for p in $(jobs -p); do kill "$p" 2> /dev/null || true; done
    rm -rf "$work" "$tmp_out"
}
trap cleanup EXIT

# One run: callgrind with collection inside gate_build and the gate_trace_<kind> functions only.
run_one() {
    local i="$1" scene="$2" spec="$3" rays="$4" rc=0
    valgrind --tool=callgrind --callgrind-out-file="$work/$i.callgrind" --collect-atstart=no \
        --toggle-collect='gate_workload::gate_build' --toggle-collect='gate_workload::gate_trace_*' \
        "$bin" "$scene" "$spec" "$rays" "$count" > "$work/$i.stdout" 2> "$work/$i.log" || rc=$?
    if [ "$rc" -ne 0 ]; then echo "$rc" > "$work/$i.failed"; fi
}

start=$SECONDS
: > "$work/workloads.tsv"
for i in "${!list[@]}"; do
    read -r scene spec rays <<< "${list[$i]}"
    printf '%s\t%s\t%s\t%s\n' "$i" "$scene" "$spec" "$rays" >> "$work/workloads.tsv"
    while [ "$(jobs -rp | wc -l)" -ge 2 ]; do wait -n || true; done
    run_one "$i" "$scene" "$spec" "$rays" &
done
wait
for i in "${!list[@]}"; do
    if [ -f "$work/$i.failed" ]; then
        echo "instructions: run '${list[$i]}' failed (exit $(cat "$work/$i.failed")):" >&2
        tail -n 20 "$work/$i.log" >&2
        exit 1
    fi
done

python3 - "$work" "$count" "$tmp_out" "$(valgrind --version)" "$(rustc -V)" << 'EOF'
import json, sys
work, count, out, valgrind, rustc = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4], sys.argv[5]
BUILD, TRACE = "gate_workload::gate_build", "gate_workload::gate_trace_"

def inclusive(path):
    """Inclusive Ir of gate_build and of each gate_trace_<kind> (the costs of the call records to
    them) and the profile's total, from a callgrind output file (names may be compressed as
    `(id) name`)."""
    names, costs, total = {}, {}, None
    pending = None  # the counted function of the call record whose cost line comes next
    call_next = False
    for line in open(path):
        line = line.rstrip("\n")
        if call_next:
            call_next = False
            if pending:
                costs[pending] = costs.get(pending, 0) + int(line.split()[-1])
            continue
        if line.startswith(("fn=", "cfn=")):
            ref = line.split("=", 1)[1]
            if ref.startswith("("):
                cid, _, name = ref.partition(")")
                name = name.strip()
                if name:
                    names[cid] = name
                name = names.get(cid, "")
            else:
                name = ref
            if line.startswith("cfn="):
                if name == BUILD:
                    pending = "build"
                elif name.startswith(TRACE):
                    pending = name[len(TRACE):]
                else:
                    pending = None
        elif line.startswith("calls="):
            call_next = True
        elif line.startswith("totals:"):
            total = int(line.split()[1])
    return costs, total

workloads = []
for row in open(f"{work}/workloads.tsv"):
    i, scene, spec, kinds = row.rstrip("\n").split("\t")
    path = f"{work}/{i}.callgrind"
    c, total = inclusive(path)
    kinds = kinds.split(",")
    if c.get("build", 0) <= 0 or any(c.get(k, 0) <= 0 for k in kinds) or sum(c.values()) != total \
            or set(c) != {"build", *kinds}:
        sys.exit(f"instructions: {path}: counts {c} do not add up to the collected {total} (or one "
                 f"is zero or missing): the toggles did not isolate the build and the traces")
    for k in kinds:
        workloads.append({
            "scene": scene, "spec": spec, "rays": k, "count": count,
            "build_instructions": c["build"],
            "trace_instructions": c[k],
            "trace_instructions_per_ray": c[k] / count,
        })
doc = {"schema_version": 1, "kind": "instructions", "valgrind": valgrind, "rustc": rustc,
       "workloads": workloads}
with open(out, "w") as f:
    json.dump(doc, f, indent=2)
    f.write("\n")
for w in workloads:
    print(f"{w['scene']:26} {w['spec']:20} {w['rays']:8} build {w['build_instructions']:>12,}"
          f"  trace {w['trace_instructions']:>13,}  ({w['trace_instructions_per_ray']:,.0f}/ray)")
EOF
mv -f "$tmp_out" "$out"
rm -rf "$target/instructions"
mv "$work" "$target/instructions"
echo "instructions: ${#list[@]} runs ($(( ${#list[@]} * ${#kinds[@]} )) workloads) in $((SECONDS - start)) s; wrote $out"
