#!/usr/bin/env bash
# Interoperability of gazestab's ROS 2 node (RustDDS via ros2-client) with a foreign DDS
# implementation: a Python Eclipse Cyclone DDS peer (PyPI `cyclonedds`, installed into a
# temporary virtualenv) publishes JointState and Imu and receives the velocity command; a
# second Python Cyclone DDS peer drives the node's control_msgs/action/PointHead server as
# rmw_cyclonedds_cpp would (goal, feedback, status, cancel, result, abort).
# MCAP: the node records the session (`--record`); the Python reference readers (PyPI `mcap`
# 1.6.0 and `mcap-ros2-support` 0.6.0, the ROS 2 decoder) decode every message of it, which
# proves gazestab's schemas and CDR; `gazestab replay` replays it; and a recording written by
# the Python writer (scripts/mcap_interop.py) is replayed by `gazestab replay`.
# Runs in a fresh network namespace with only loopback when permitted (else plain loopback
# on a private DDS domain); every step is bounded in time. Prints one final line
#   ros2-interop: PASS | FAIL (<reason>) | SKIP (<reason>)
# and exits 0 on PASS or SKIP, 1 on FAIL. Needs network access to PyPI for the install.
# When the environment variable CI is set and not empty (e.g. CI=true, as .ci/run sets it),
# there is no SKIP: what would be skipped (no python3, cyclonedds not installable) is a FAIL
# (exit 1), because CI must not pass a check it could not make.
set -u
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
WORK="$(mktemp -d /tmp/gazestab-interop.XXXXXX)"
trap 'rm -rf "$WORK"' EXIT
result() {
  local r="$1"
  if [ "${r%% *}" = SKIP ] && [ -n "${CI:-}" ]; then
    r="FAIL (CI is set, so no skip: ${r#SKIP (}"
  fi
  echo "ros2-interop: $r"
  [ "${r%% *}" = FAIL ] && exit 1
  exit 0
}

command -v python3 >/dev/null || result "SKIP (no python3)"
if ! timeout 300 bash -c "python3 -m venv '$WORK/venv' && '$WORK/venv/bin/pip' install -q 'cyclonedds>=0.10' 'mcap==1.6.0' 'mcap-ros2-support==0.6.0'" \
    >"$WORK/pip.log" 2>&1; then
  tail -5 "$WORK/pip.log"
  result "SKIP (could not install cyclonedds, mcap, mcap-ros2-support from PyPI)"
fi
(cd "$ROOT" && timeout 900 cargo build --release --quiet) || result "FAIL (cargo build)"
BIN="${CARGO_TARGET_DIR:-$ROOT/target}/release/gazestab"
[ -x "$BIN" ] || result "FAIL (no binary at $BIN)"
NAMES="$("$BIN" inspect --robot armar3 --json | "$WORK/venv/bin/python" -c \
  'import json,sys; print(",".join(j["name"] for j in json.load(sys.stdin)["joints"]))')" \
  || result "FAIL (gazestab inspect)"
NCMD="$("$BIN" inspect --robot armar3 --json | "$WORK/venv/bin/python" -c \
  'import json,sys; print(sum(1 for j in json.load(sys.stdin)["joints"] if j["controlled"]))')"
CAMERA="$("$WORK/venv/bin/python" -c \
  'import sys, tomllib; print(tomllib.load(open(sys.argv[1], "rb"))["camera"]["link"])' \
  "$ROOT/robots/armar3/head.toml")" || result "FAIL (the camera link of robots/armar3/head.toml)"
# The PointHead peer speaks rmw_cyclonedds_cpp's request/reply mapping; goals need kp > 0.
printf '[controller]\nkp = 4.0\n[point_head]\nservice_mapping = "cyclone"\n' > "$WORK/point_head.toml"
DOMAIN=$((100 + $$ % 100))
RUN="'$BIN' ros2 --domain-id $DOMAIN --duration 12 --record '$WORK/node.mcap' > '$WORK/node.log' 2>&1 &
NODE=\$!
sleep 0.5
timeout 30 '$WORK/venv/bin/python' '$ROOT/scripts/ros2_interop_peer.py' $DOMAIN '$NAMES' $NCMD 6
RC=\$?
kill \$NODE 2>/dev/null; wait \$NODE 2>/dev/null
[ \$RC -eq 0 ] || exit \$RC
'$BIN' ros2 --domain-id $DOMAIN --duration 20 --config '$WORK/point_head.toml' > '$WORK/node_point_head.log' 2>&1 &
NODE=\$!
sleep 0.5
timeout 30 '$WORK/venv/bin/python' '$ROOT/scripts/ros2_interop_point_head.py' $DOMAIN '$NAMES' '$CAMERA'
RC=\$?
kill \$NODE 2>/dev/null; wait \$NODE 2>/dev/null
exit \$RC"
LO='ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo'
if unshare -n bash -c "$LO" >/dev/null 2>&1; then
  echo "ros2-interop: in a fresh network namespace (loopback only), domain $DOMAIN"
  timeout -k 5 100 unshare -n bash -c "$LO && { $RUN; }"
else
  echo "ros2-interop: unshare -n not permitted; plain loopback, domain $DOMAIN"
  timeout -k 5 100 bash -c "$RUN"
fi
RC=$?
echo "--- node log"; tail -5 "$WORK/node.log"
[ -f "$WORK/node_point_head.log" ] && { echo "--- node log (PointHead)"; tail -8 "$WORK/node_point_head.log"; }
[ $RC -eq 0 ] || result "FAIL (peer exit $RC)"

echo "--- MCAP"
PY="$WORK/venv/bin/python"
MI="$ROOT/scripts/mcap_interop.py"
[ -s "$WORK/node.mcap" ] || result "FAIL (the node wrote no MCAP recording)"
timeout 120 "$PY" "$MI" read "$WORK/node.mcap" "$NCMD" \
  || result "FAIL (the Python mcap-ros2 decoder could not read the node's recording)"
timeout 120 "$BIN" replay "$WORK/node.mcap" --out "$WORK/replay-node" \
  || result "FAIL (gazestab replay of the node's recording)"
timeout 120 "$PY" "$MI" write "$WORK/py.mcap" "$NAMES" || result "FAIL (the Python mcap writer)"
timeout 120 "$BIN" replay "$WORK/py.mcap" --out "$WORK/replay-py" \
  || result "FAIL (gazestab replay of the Python-written recording)"
timeout 30 "$PY" "$MI" check-replay "$WORK/replay-py/summary.json" \
  || result "FAIL (the replay of the Python-written recording)"
result "PASS"
