#!/usr/bin/env bash
# Check a report (`accel-bench report --out DIR`) in a real browser: open DIR/index.html in headless
# Chromium, fail if any image, plot or linked file does not load, and save a screenshot.
#
#   bash scripts/check-report.sh REPORT_DIR_OR_INDEX_HTML [SCREENSHOT.png]
#
# The screenshot defaults to REPORT_DIR/screenshot.png (1280 px wide, the page's full height, at
# least 2000 px). Installs Debian's chromium and chromium-driver with apt-get when they are missing
# (as root; otherwise says what to install). The browser part is scripts/check_report.py (Python 3
# standard library, W3C WebDriver through chromedriver); see there for what counts as loaded.
#
# Exit status: 0 everything loaded; 1 something is broken (each named on stderr) or index.html is
# missing or shows no image; 2 the check could not run (no browser, bad arguments, time limit).
# CHROMIUM / CHROMEDRIVER override the binaries; CHECK_REPORT_TIMEOUT (s, default 60) bounds the
# browser part.
set -euo pipefail

SCRIPT_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
CHROMIUM="${CHROMIUM:-/usr/bin/chromium}"
CHROMEDRIVER="${CHROMEDRIVER:-/usr/bin/chromedriver}"
TIMEOUT="${CHECK_REPORT_TIMEOUT:-60}"

log() { echo "check-report: $*" >&2; }
fail() { log "FAIL: $*"; exit 1; }
die() { log "error: $*"; exit 2; }

usage() {
    echo "usage: $0 REPORT_DIR_OR_INDEX_HTML [SCREENSHOT.png]" >&2
    exit 2
}

if [ $# -lt 1 ] || [ $# -gt 2 ]; then usage; fi
case "$1" in -h | --help) usage ;; esac

if [ -d "$1" ]; then
    report_dir="$(cd "$1" && pwd)"
    index="$report_dir/index.html"
else
    report_dir="$(cd "$(dirname "$1")" 2>/dev/null && pwd)" || fail "no such folder: $(dirname "$1")"
    index="$report_dir/$(basename "$1")"
fi
screenshot="${2:-$report_dir/screenshot.png}"
case "$screenshot" in /*) ;; *) screenshot="$PWD/$screenshot" ;; esac

[ -f "$index" ] || fail "$index does not exist (write it with: accel-bench report --results FILE --out DIR)"
grep -qi '<img[[:space:]]' "$index" || fail "$index has no <img> at all (a report shows its plots as images)"
[ -d "$(dirname "$screenshot")" ] || die "the screenshot's folder $(dirname "$screenshot") does not exist"

# --- Chromium, chromedriver and Python 3: installed from Debian when missing --------------------
missing=()
[ -x "$CHROMIUM" ] || missing+=(chromium)
[ -x "$CHROMEDRIVER" ] || missing+=(chromium-driver)
command -v python3 >/dev/null 2>&1 || missing+=(python3)
if [ ${#missing[@]} -gt 0 ]; then
    if [ "$(id -u)" -ne 0 ]; then
        die "missing ${missing[*]}: install as root with: apt-get install --no-install-recommends ${missing[*]} (or set CHROMIUM / CHROMEDRIVER)"
    fi
    command -v apt-get >/dev/null 2>&1 ||
        die "missing ${missing[*]} and no apt-get on this machine: install Chromium and its chromedriver by hand, then set CHROMIUM / CHROMEDRIVER"
    log "installing ${missing[*]} (apt-get)"
    export DEBIAN_FRONTEND=noninteractive
    apt_log="$(mktemp)"
    if ! { apt-get update -qq && apt-get install -y -qq --no-install-recommends "${missing[@]}"; } \
        >"$apt_log" 2>&1; then
        cat "$apt_log" >&2
        rm -f "$apt_log"
        die "apt-get could not install ${missing[*]}"
    fi
    rm -f "$apt_log"
    if [ ! -x "$CHROMIUM" ] || [ ! -x "$CHROMEDRIVER" ]; then
        die "apt-get installed ${missing[*]} but $CHROMIUM or $CHROMEDRIVER is still missing"
    fi
fi

# --- The browser check --------------------------------------------------------------------------
# In the background so that a signal reaches this script at once; the traps pass it on, and the
# Python side then quits the browser session and kills chromedriver's process group.
checker=""
# shellcheck disable=SC2317  # called by the EXIT trap
cleanup() {
    if [ -n "$checker" ] && kill -0 "$checker" 2>/dev/null; then
        kill -TERM "$checker" 2>/dev/null || true
        wait "$checker" 2>/dev/null || true
    fi
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
trap 'exit 129' HUP

# `timeout` is the backstop should the checker's own deadline fail: SIGTERM, then SIGKILL.
timeout --kill-after=10 "$((${TIMEOUT%.*} + 30))" \
    python3 "$SCRIPT_DIR/check_report.py" --chromium "$CHROMIUM" --chromedriver "$CHROMEDRIVER" \
    --timeout "$TIMEOUT" "$index" "$screenshot" &
checker=$!
rc=0
wait "$checker" || rc=$?
checker=""
case "$rc" in
    0 | 1 | 2) exit "$rc" ;;
    124 | 137) die "the browser check did not finish within $((${TIMEOUT%.*} + 30)) s and was killed" ;;
    *) die "the browser check ended with status $rc" ;;
esac
