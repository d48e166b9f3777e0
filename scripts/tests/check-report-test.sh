#!/usr/bin/env bash
# Test of scripts/check-report.sh: a report whose images and links all load passes; one with a
# corrupt plot, a missing plot, a missing linked file, invalid JSON, a dangling #anchor and a
# corrupt linked-only SVG fails and names each; a page without images and a missing index.html
# fail. Also checks a real `accel-bench report` when a built accel-bench binary is there.
#
# Needs Chromium: without /usr/bin/chromium (or $CHROMIUM) the test is skipped with a message,
# unless CI=true, where it runs (and check-report.sh installs Chromium, as root).
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
check="$root/scripts/check-report.sh"
CHROMIUM="${CHROMIUM:-/usr/bin/chromium}"

if [ ! -x "$CHROMIUM" ] && [ "${CI:-}" != "true" ]; then
    echo "check-report-test: skipped: no Chromium at $CHROMIUM (set CI=true to install it and run)"
    exit 0
fi

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
failures=0
pass() { echo "check-report-test: ok: $*"; }
bad() {
    echo "check-report-test: FAILED: $*" >&2
    failures=$((failures + 1))
}

# Runs check-report.sh; sets $rc, $out (stdout + stderr).
run_check() {
    rc=0
    out="$(bash "$check" "$@" 2>&1)" || rc=$?
}

# expect_fail NAME ARGS... : check-report.sh exits 1.
expect_fail() {
    local name="$1"
    shift
    run_check "$@"
    if [ "$rc" -eq 1 ]; then pass "$name: exit 1"; else bad "$name: exit $rc, expected 1: $out"; fi
}

# expect_named NAME NEEDLE... : every needle appears in a BROKEN line of $out.
expect_named() {
    local name="$1" needle
    shift
    for needle in "$@"; do
        if grep -F "BROKEN" <<<"$out" | grep -qF -- "$needle"; then
            pass "$name names $needle"
        else
            bad "$name does not name $needle: $out"
        fi
    done
}

# A small PNG (w x h, one colour) and an SVG, written with Python's standard library.
write_png() {
    python3 - "$1" "$2" "$3" <<'PY'
import struct, sys, zlib
path, w, h = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
def chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
raw = b"".join(b"\x00" + b"\x30\x80\xc0" * w for _ in range(h))
png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
       + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))
open(path, "wb").write(png)
PY
}
write_svg() {
    printf '%s\n' '<svg xmlns="http://www.w3.org/2000/svg" width="400" height="200" viewBox="0 0 400 200">' \
        '<rect x="10" y="10" width="380" height="180" fill="#3080c0"/></svg>' >"$1"
}
png_dims() {
    python3 -c 'import struct,sys; d=open(sys.argv[1],"rb").read(24); print(*struct.unpack(">II", d[16:24]))' "$1"
}

# --- a synthetic report: every kind of reference check_report.py looks at ----------------------
good="$tmp/good"
mkdir -p "$good/plots"
write_svg "$good/a.svg"
write_svg "$good/plots/b.svg"
write_svg "$good/linked.svg"
write_png "$good/c.png" 64 32
echo "# summary" >"$good/summary.md"
echo '{"kind": "run"}' >"$good/results.json"
cat >"$good/index.html" <<'HTML'
<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>test report</title></head>
<body>
<ul><li><a href="#a.svg">a.svg</a></li><li><a href="#c.png">c.png</a></li></ul>
<figure id="a.svg"><a href="a.svg"><img src="a.svg" alt="a"></a></figure>
<figure id="c.png"><a href="c.png"><img src="c.png" alt="c"></a></figure>
<object data="plots/b.svg" type="image/svg+xml"></object>
<p><a href="linked.svg">linked only</a> <a href="summary.md">summary.md</a>
<a href="results.json">results.json</a></p>
</body></html>
HTML

run_check "$good"
if [ "$rc" -eq 0 ] && grep -qE '^check-report: 3 images, 7 links, all loaded; screenshot at ' <<<"$out"; then
    pass "good report: $out"
else
    bad "good report: exit $rc: $out"
fi
if [ -f "$good/screenshot.png" ]; then
    read -r w h < <(png_dims "$good/screenshot.png")
    if [ "$w" -ge 1280 ] && [ "$h" -ge 2000 ]; then pass "screenshot ${w}x${h}"; else bad "screenshot ${w}x${h}"; fi
else
    bad "no screenshot at $good/screenshot.png"
fi
run_check "$good/index.html" "$tmp/explicit.png"
if [ "$rc" -eq 0 ] && [ -s "$tmp/explicit.png" ]; then pass "index.html path and screenshot path"; else bad "explicit paths: exit $rc: $out"; fi

# --- the same report, broken in every way -------------------------------------------------------
broken="$tmp/broken"
cp -r "$good" "$broken"
rm -f "$broken/screenshot.png"
echo "garbage, not an SVG <<<" >"$broken/a.svg"   # an <img> the browser cannot decode
rm "$broken/c.png"                                # a missing <img>
rm "$broken/plots/b.svg"                          # a missing <object>
head -c 40 "$good/linked.svg" >"$broken/linked.svg" # a truncated SVG behind a link only
rm "$broken/summary.md"                           # a missing linked file
echo '{"kind": ' >"$broken/results.json"          # invalid JSON
sed -i 's|href="#c.png"|href="#nowhere"|' "$broken/index.html" # a dangling in-page link
expect_fail "broken report" "$broken"
expect_named "broken report" '<img src="a.svg">' '<img src="c.png">' '<object data="plots/b.svg">' \
    '<a href="linked.svg">' '<a href="summary.md">' '<a href="results.json">' '<a href="#nowhere">'

# --- no images, no index.html -------------------------------------------------------------------
mkdir -p "$tmp/noimg"
echo '<!DOCTYPE html><html><body><p>nothing drawn</p></body></html>' >"$tmp/noimg/index.html"
expect_fail "page without images" "$tmp/noimg"
mkdir -p "$tmp/empty"
expect_fail "missing index.html" "$tmp/empty"

# --- a real report, when accel-bench is built ----------------------------------------------------
bin=""
for b in "${ACCEL_BENCH:-}" "$root/target/release/accel-bench" "$root/target/debug/accel-bench"; do
    if [ -n "$b" ] && [ -x "$b" ]; then
        bin="$b"
        break
    fi
done
if [ -n "$bin" ]; then
    real="$tmp/real"
    "$bin" run --scene cornell_box --count 64 --repeats 1 --accel bruteforce kdtree \
        --out "$real/results.json" >"$tmp/run.log" 2>&1 || { cat "$tmp/run.log" >&2; bad "accel-bench run"; }
    "$bin" report --results "$real/results.json" --out "$real" >>"$tmp/run.log" 2>&1 ||
        { cat "$tmp/run.log" >&2; bad "accel-bench report"; }
    run_check "$real"
    if [ "$rc" -eq 0 ]; then pass "accel-bench report: $out"; else bad "accel-bench report: exit $rc: $out"; fi
    echo "not an svg" >"$real/time_ratio.svg"
    expect_fail "accel-bench report with a corrupt plot" "$real"
    expect_named "accel-bench report with a corrupt plot" '<img src="time_ratio.svg">'
else
    echo "check-report-test: no accel-bench binary in target/: the real-report case is skipped"
fi

if [ "$failures" -gt 0 ]; then
    echo "check-report-test: $failures check(s) failed" >&2
    exit 1
fi
echo "check-report-test: all passed"
