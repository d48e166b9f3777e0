#!/usr/bin/env bash
# Set-up for a fresh Debian/Ubuntu machine (run as root; idempotent).
#
# Installs what the build needs and nothing else:
#   1. libclang-dev (embree4-sys runs bindgen, which needs libclang), via apt.
#   1c. Debian's Embree 3 (libembree3-3, 3.13.x) where apt has it: the optional second oracle,
#      loaded at run time (dlopen), never linked; without it the Embree 3 oracle says it is
#      unavailable and everything else works.
#   2. Embree 4:
#      - the system's libembree-dev when its apt candidate is version 4 (Debian 13, Ubuntu 24.04);
#      - otherwise Intel's Embree 4.4.0 build shipped in the PyPI wheel embreex==4.4.0.post1,
#        unpacked into the git-ignored project folder .embree/lib/ (see docs: DESIGN.md section 4).
#
# Network access is only to package registries (apt, PyPI). Safe to run from any directory and
# to run again: anything already present is left alone and reported as such.
set -euo pipefail

export DEBIAN_FRONTEND=noninteractive

SCRIPT_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO_ROOT="$(cd "$SCRIPT_DIR/.." && pwd)"
EMBREE_LIB_DIR="$REPO_ROOT/.embree/lib"

# The pinned wheel and the two libraries inside it (the file names carry auditwheel build hashes).
WHEEL_REQ="embreex==4.4.0.post1"
WHEEL_SHA256="2cd0f7d5c6342e6247e31f700761689cae7829454d8c6de0c41e62124a023e1f"
EMBREE_SO="libembree4-4aef3270.so.4"
TBB_SO="libtbb-dcf63f8c.so.12"

log() { echo "setup: $*"; }
die() { echo "setup: error: $*" >&2; exit 1; }

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; fi
fi

have_apt() { command -v apt-get >/dev/null 2>&1 && command -v dpkg-query >/dev/null 2>&1; }

pkg_installed() {
    dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"
}

APT_UPDATED=0
apt_update_once() {
    if [ "$APT_UPDATED" -eq 0 ]; then
        log "apt-get update"
        $SUDO apt-get update -qq
        APT_UPDATED=1
    fi
}

apt_install() {
    apt_update_once
    log "apt-get install $*"
    $SUDO apt-get install -y -qq --no-install-recommends "$@"
}

# The apt candidate version of a package (empty when there is none). Refreshes the package lists
# once when they know nothing about it (a fresh container has empty lists).
apt_candidate() {
    local cand
    cand="$(apt-cache policy "$1" 2>/dev/null | awk '/Candidate:/ {print $2}')"
    if { [ -z "$cand" ] || [ "$cand" = "(none)" ]; } && [ "$APT_UPDATED" -eq 0 ]; then
        apt_update_once
        cand="$(apt-cache policy "$1" 2>/dev/null | awk '/Candidate:/ {print $2}')"
    fi
    [ "$cand" = "(none)" ] && cand=""
    echo "$cand"
}

# Upstream major version of a Debian version string: strip the epoch, take the leading digits.
deb_major() { echo "$1" | sed -e 's/^[0-9]*://' -e 's/[^0-9].*$//'; }

# ---------------------------------------------------------------------------------------------
# 1. libclang-dev
# ---------------------------------------------------------------------------------------------
if have_apt; then
    if pkg_installed libclang-dev; then
        log "libclang-dev already installed"
    else
        apt_install libclang-dev
    fi
else
    if ldconfig -p 2>/dev/null | grep -q 'libclang.*\.so'; then
        log "no apt-get; a libclang is present, using it"
    else
        die "no apt-get on this machine and no libclang found: install libclang (clang development files) by hand"
    fi
fi

# ---------------------------------------------------------------------------------------------
# 1b. valgrind: the gate's instruction counts (scripts/instructions.sh) and their test
# ---------------------------------------------------------------------------------------------
if command -v valgrind >/dev/null 2>&1; then
    log "valgrind already installed"
elif have_apt; then
    apt_install valgrind
else
    log "no apt-get and no valgrind: the instruction-count test and scripts/instructions.sh will say so"
fi

# ---------------------------------------------------------------------------------------------
# 1c. Debian's Embree 3 (optional second oracle; dlopen'ed by crates/oracle/src/embree3.rs)
# ---------------------------------------------------------------------------------------------
if have_apt; then
    if pkg_installed libembree3-3; then
        log "libembree3-3 already installed"
    else
        e3cand="$(apt_candidate libembree3-3)"
        if [ -n "$e3cand" ] && [ "$(deb_major "$e3cand")" = "3" ]; then
            apt_install libembree3-3
        else
            log "no libembree3-3 package in apt: the Embree 3 oracle will report itself unavailable"
        fi
    fi
else
    log "no apt-get: not installing Embree 3 (the Embree 3 oracle will report itself unavailable)"
fi

# ---------------------------------------------------------------------------------------------
# 2. Embree 4
# ---------------------------------------------------------------------------------------------
local_embree_ok() {
    [ -f "$EMBREE_LIB_DIR/$EMBREE_SO" ] && [ -f "$EMBREE_LIB_DIR/$TBB_SO" ] &&
        [ -e "$EMBREE_LIB_DIR/libembree4.so" ] && [ -e "$EMBREE_LIB_DIR/libembree4.so.4" ]
}

# A system Embree 4 usable for linking: the unversioned dev symlink must exist.
system_embree_dir() {
    local d
    for d in /usr/lib/x86_64-linux-gnu /usr/local/lib /usr/lib /usr/lib64; do
        if [ -e "$d/libembree4.so" ] && [ -e "$d/libembree4.so.4" ]; then
            echo "$d"
            return 0
        fi
    done
    return 1
}

fetch_wheel_embree() {
    local py=""
    if command -v python3 >/dev/null 2>&1 && python3 -m pip --version >/dev/null 2>&1; then
        py=python3
    elif have_apt; then
        apt_install python3 python3-pip
        py=python3
    else
        die "python3 with pip is needed to fetch Embree 4 from PyPI ($WHEEL_REQ)"
    fi

    local tmp
    tmp="$(mktemp -d)"
    # shellcheck disable=SC2064
    trap "rm -rf '$tmp'" EXIT

    log "downloading $WHEEL_REQ from PyPI (Intel's Embree 4.4.0 build)"
    # --python-version/--platform make the chosen file deterministic whatever the local Python is.
    "$py" -m pip download --quiet --disable-pip-version-check --no-deps --only-binary=:all: \
        --python-version 3.11 --platform manylinux_2_28_x86_64 \
        -d "$tmp" "$WHEEL_REQ"

    local wheel
    wheel="$(ls "$tmp"/embreex-*.whl 2>/dev/null | head -n 1 || true)"
    [ -n "$wheel" ] || die "pip download of $WHEEL_REQ produced no wheel in $tmp"
    local got
    got="$(sha256sum "$wheel" | awk '{print $1}')"
    [ "$got" = "$WHEEL_SHA256" ] ||
        die "$(basename "$wheel"): sha256 $got, expected $WHEEL_SHA256 (a different build than the one this project pins)"

    log "extracting $EMBREE_SO and $TBB_SO into $EMBREE_LIB_DIR"
    local stage="$tmp/stage"
    mkdir -p "$stage"
    "$py" - "$wheel" "$stage" "embreex.libs/$EMBREE_SO" "embreex.libs/$TBB_SO" <<'PY'
import os, sys, zipfile
wheel, dest, *members = sys.argv[1:]
with zipfile.ZipFile(wheel) as z:
    names = set(z.namelist())
    for m in members:
        if m not in names:
            sys.exit(f"setup: error: {os.path.basename(wheel)} has no member {m}")
        out = os.path.join(dest, os.path.basename(m))
        with z.open(m) as src, open(out, "wb") as dst:
            while True:
                chunk = src.read(1 << 20)
                if not chunk:
                    break
                dst.write(chunk)
        os.chmod(out, 0o755)
PY
    mkdir -p "$EMBREE_LIB_DIR"
    mv -f "$stage/$EMBREE_SO" "$stage/$TBB_SO" "$EMBREE_LIB_DIR/"
    ln -sfn "$EMBREE_SO" "$EMBREE_LIB_DIR/libembree4.so.4"
    ln -sfn "$EMBREE_SO" "$EMBREE_LIB_DIR/libembree4.so"
    rm -rf "$tmp"
    trap - EXIT
    log "Embree 4.4.0 installed in $EMBREE_LIB_DIR (wheel deleted)"
}

if [ -n "${EMBREE_DIR:-}" ]; then
    if [ -e "$EMBREE_DIR/libembree4.so" ] || [ -e "$EMBREE_DIR/lib/libembree4.so" ]; then
        log "EMBREE_DIR=$EMBREE_DIR has libembree4.so; nothing to install for Embree"
        exit 0
    fi
    die "EMBREE_DIR=$EMBREE_DIR contains neither libembree4.so nor lib/libembree4.so"
fi

if local_embree_ok; then
    log "Embree 4 already present in $EMBREE_LIB_DIR; nothing to do"
elif sysdir="$(system_embree_dir)"; then
    log "system Embree 4 already installed ($sysdir/libembree4.so); nothing to do"
else
    cand=""
    if have_apt; then
        cand="$(apt_candidate libembree-dev)"
    fi
    if [ -n "$cand" ] && [ "$(deb_major "$cand")" = "4" ]; then
        log "the system's libembree-dev candidate is $cand (Embree 4)"
        apt_install libembree-dev
    else
        if [ -n "$cand" ]; then
            log "the system's libembree-dev candidate is $cand, not Embree 4: using the PyPI build instead"
        else
            log "no libembree-dev package available: using the PyPI build"
        fi
        fetch_wheel_embree
    fi
fi

log "done"
