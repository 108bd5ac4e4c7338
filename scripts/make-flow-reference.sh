#!/usr/bin/env bash
# Regenerates the Farnebäck reference data in tests/data/farneback/ (frame pairs, ground truth,
# OpenCV's flow; see tests/data/farneback/README.md) with pinned versions: creates a temporary
# virtualenv, installs opencv-python-headless and numpy from PyPI at the versions below, runs
# scripts/make-flow-reference.py and removes the virtualenv. Needs python3 and PyPI.
#
# Usage: scripts/make-flow-reference.sh [OUT_DIR]     (default tests/data/farneback)
set -euo pipefail

repo="$(cd "$(dirname "$0")/.." && pwd)"
work="$(mktemp -d "${TMPDIR:-/tmp}/make-flow-reference.XXXXXX")"
trap 'rm -rf "$work"' EXIT

echo "== virtualenv in $work/venv: opencv-python-headless==5.1.0.95, numpy==2.4.6"
python3 -m venv "$work/venv"
"$work/venv/bin/pip" install --quiet --disable-pip-version-check \
  opencv-python-headless==5.1.0.95 numpy==2.4.6
"$work/venv/bin/python" "$repo/scripts/make-flow-reference.py" "${1:-$repo/tests/data/farneback}"
