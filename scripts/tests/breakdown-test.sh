#!/usr/bin/env bash
# Test of scripts/breakdown.sh against scripts/profile.sh: on one small workload both count the
# instructions of the same trace (the same binary, arguments and --toggle-collect), so the totals
# they print must be equal, and breakdown.sh's groups must add up to its total (it checks that
# itself and fails otherwise). A breakdown that drops part of the trace (as one that kept only
# the functions named `*_batch*` did: 264 instructions per bunny ray against 2 727) fails here.
#
# Needs valgrind: without it the test is skipped with a message, unless CI=true, where it fails.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$root"
if ! command -v valgrind > /dev/null; then
    if [ "${CI:-}" = "true" ]; then
        echo "breakdown-test: FAILED: valgrind is not installed" >&2
        exit 1
    fi
    echo "breakdown-test: skipped: valgrind is not installed"
    exit 0
fi
args=(bunny_lowres kdtree primary 256)
prof="$(bash scripts/profile.sh "${args[@]}")"
brk="$(bash scripts/breakdown.sh "${args[@]}")"
# The first total line's figure (awk, not `sed | head`: under pipefail head's early exit is a
# SIGPIPE failure).
total() { awk '/^instructions in the trace: /{ print $5; exit }'; }
p="$(total <<< "$prof")"
b="$(total <<< "$brk")"
if [ -z "$p" ] || [ -z "$b" ] || [ "$p" -le 0 ]; then
    echo "breakdown-test: FAILED: no instruction total (profile.sh: '$p', breakdown.sh: '$b')" >&2
    printf '%s\n---\n%s\n' "$prof" "$brk" >&2
    exit 1
fi
if [ "$p" != "$b" ]; then
    echo "breakdown-test: FAILED: profile.sh counts $p instructions, breakdown.sh $b" >&2
    printf '%s\n' "$brk" >&2
    exit 1
fi
grep -q 'per node visit' <<< "$brk" || { echo "breakdown-test: FAILED: no per-node figure" >&2; exit 1; }
echo "breakdown-test: ok: both count $p instructions (${args[*]})"
