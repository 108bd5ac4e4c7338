#!/usr/bin/env bash
# Installs the MuJoCo library that the `mujoco` feature (crates/mujoco, mujoco-rs
# 7.0.0+mj-3.17.0) links against: libmujoco.so 3.17.0 exactly, taken from the PyPI wheel
# `mujoco==3.17.0` (the only registry build of the C library this machine reaches), and,
# when run as root and they are missing, Debian's EGL/Mesa packages for headless rendering.
#
#   scripts/setup-mujoco.sh [DIR]      (default: $HOME/.cache/gazestab-mujoco/3.17.0)
#
# Idempotent: a DIR that already holds the library is left as it is. On success it prints the
# two exports to use (the last lines of its output, in `export NAME=VALUE` form, so
# `eval "$(scripts/setup-mujoco.sh | grep ^export)"` works). It exits non-zero, with the
# reason on stderr, when the library cannot be had (no pip, PyPI unreachable, no unzip tool).
set -euo pipefail

MUJOCO_VERSION=3.17.0
DIR="${1:-${GAZESTAB_MUJOCO_DIR:-$HOME/.cache/gazestab-mujoco/$MUJOCO_VERSION}}"
LIB="libmujoco.so.$MUJOCO_VERSION"

fail() { echo "setup-mujoco: $*" >&2; exit 1; }

if [ ! -f "$DIR/$LIB" ]; then
    command -v python3 >/dev/null || fail "python3 is needed to download the mujoco==$MUJOCO_VERSION wheel from PyPI"
    python3 -m pip --version >/dev/null 2>&1 || fail "pip (python3 -m pip) is needed to download the mujoco==$MUJOCO_VERSION wheel from PyPI"
    tmp="$(mktemp -d)"
    trap 'rm -rf "$tmp"' EXIT
    echo "setup-mujoco: downloading the mujoco==$MUJOCO_VERSION wheel from PyPI" >&2
    python3 -m pip download --quiet --no-deps --only-binary=:all: -d "$tmp" "mujoco==$MUJOCO_VERSION" >&2 \
        || fail "pip could not download mujoco==$MUJOCO_VERSION (is PyPI reachable? is there a wheel for $(uname -m), python $(python3 -c 'import sys; print(sys.version.split()[0])')?)"
    wheel="$(ls "$tmp"/mujoco-"$MUJOCO_VERSION"-*.whl 2>/dev/null | head -n1)"
    [ -n "$wheel" ] || fail "pip ran but left no mujoco-$MUJOCO_VERSION wheel in $tmp"
    python3 - "$wheel" "$tmp/x" "mujoco/$LIB" <<'PY' || fail "the wheel $wheel has no mujoco/$LIB"
import sys, zipfile
wheel, out, member = sys.argv[1:]
with zipfile.ZipFile(wheel) as z:
    z.extract(member, out)
PY
    mkdir -p "$DIR" || fail "cannot create $DIR"
    mv "$tmp/x/mujoco/$LIB" "$DIR/$LIB.part"
    mv "$DIR/$LIB.part" "$DIR/$LIB"
fi
ln -sfn "$LIB" "$DIR/libmujoco.so"
ln -sfn "$LIB" "$DIR/libmujoco.so.3"

# Headless offscreen rendering (the rendered camera): EGL on Mesa's software renderer.
missing=()
for p in libegl1 libegl-mesa0 libgl1-mesa-dri; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ "${#missing[@]}" -gt 0 ]; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        echo "setup-mujoco: installing ${missing[*]} (EGL for offscreen rendering)" >&2
        (apt-get install -y -qq "${missing[@]}" >&2 || { apt-get update -qq >&2 && apt-get install -y -qq "${missing[@]}" >&2; }) \
            || fail "apt-get could not install ${missing[*]}"
    else
        echo "setup-mujoco: warning: ${missing[*]} missing (not root): the rendered camera (--camera rendered) will fail; the geometric camera works" >&2
    fi
fi

echo "setup-mujoco: libmujoco $MUJOCO_VERSION is in $DIR" >&2
echo "export MUJOCO_DYNAMIC_LINK_DIR=$DIR"
echo "export LD_LIBRARY_PATH=$DIR\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}"
