#!/bin/sh
# Runs irfront against Aravis's fake GigE Vision camera inside a private network
# namespace that has only `lo` (Aravis discovery broadcasts on every interface; tests
# may only use loopback). Needs root, iproute2, aravis-tools, and a build with
# `--features aravis`.
#   tests/python/run_aravis_test.sh [path/to/irfront] [stream|loss]
# stream: a few seconds of frames through the whole pipeline (irfront is SIGKILLed, the
#         MCAP is read up to its last complete chunk).
# loss:   the fake camera is SIGKILLed mid-stream and started again ARAVIS_DOWN_S (6) s
#         after irfront noticed; irfront must reconnect by itself, frames must flow
#         again, the frame clock must go on across the outage, and the outage must be
#         in the MCAP (log lines and the source_lost / source_reconnects counters).
set -eu
IRFRONT=${1:-target/debug/irfront}
MODE=${2:-stream}
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
. "$(dirname "$0")/../../tools/scripts/fake_camera.sh"
fake_camera_rig 128 96 300.0 10.0 > "$DIR/rig.toml"
{ echo "rig = \"$DIR/rig.toml\""; fake_camera_source 20; cat <<TOML
[mcap]
dir = "$DIR/mcap"
flush_s = 0.2
[bursts]
mode = "frames"
frames_per_burst = 10
[freestream]
kind = "fixed"
value_c = 10.0
TOML
} > "$DIR/flight.toml"
if [ "$MODE" = stream ]; then
unshare -n sh -c "
  ip link set lo up
  arv-fake-gv-camera-0.8 -i 127.0.0.1 >/dev/null 2>&1 &
  CAM=\$!
  sleep 1
  timeout -s KILL 6 '$IRFRONT' run --config '$DIR/flight.toml' || true
  kill \$CAM
"
F=$(ls "$DIR"/mcap/*.mcap | head -1)
python3 "$(dirname "$0")/read_mcap.py" --truncated "$F" | tee "$DIR/out.json"
python3 - "$DIR/out.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
n = m["topics"].get("/irfront/front", 0)
assert n >= 10, f"only {n} frames from the fake camera"
assert m["topics"].get("/irfront/burst/summary", 0) >= 1
print(f"aravis fake camera: {n} frames processed")
PY
exit 0
fi

# loss (runs inside the namespace); wait_for FILE TEXT SECONDS polls FILE for TEXT.
cat > "$DIR/loss.sh" <<'SH'
set -u
IRFRONT=$1 DIR=$2 DOWN_S=${3:-6}
wait_for() {
  i=0
  while ! grep -q "$2" "$1" 2>/dev/null; do
    i=$((i + 1))
    [ $i -gt $(($3 * 10)) ] && { echo "timed out waiting for '$2' in $1"; return 1; }
    sleep 0.1
  done
}
ip link set lo up
arv-fake-gv-camera-0.8 -i 127.0.0.1 >"$DIR/cam1.log" 2>&1 &
CAM=$!
sleep 1
"$IRFRONT" run --config "$DIR/flight.toml" 2>"$DIR/irfront.stderr" &
IRF=$!
ok=0
# Let frames flow (20 fps), then pull the camera.
sleep 4
kill -KILL $CAM
wait $CAM 2>/dev/null
if wait_for "$DIR/irfront.stderr" "camera lost" 20; then
  sleep "$DOWN_S"
  arv-fake-gv-camera-0.8 -i 127.0.0.1 >"$DIR/cam2.log" 2>&1 &
  CAM=$!
  if wait_for "$DIR/irfront.stderr" "camera back after" 40; then
    sleep 3
    ok=1
  fi
fi
kill -TERM $IRF
wait $IRF
rc=$?
kill $CAM 2>/dev/null
wait $CAM 2>/dev/null
cat "$DIR/irfront.stderr" >&2
[ $ok = 1 ] && [ $rc = 0 ]
SH
unshare -n sh "$DIR/loss.sh" "$IRFRONT" "$DIR" "${ARAVIS_DOWN_S:-6}"
F=$(ls "$DIR"/mcap/*.mcap | head -1)
python3 "$(dirname "$0")/read_mcap.py" "$F" > "$DIR/out.json"
python3 - "$DIR/out.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
diag = m["diagnostics"]
last = diag[-1]
assert last["source_lost"] >= 1, last
assert last["source_reconnects"] >= 1, last
# Frames processed before the outage was first counted, and at the end.
at_loss = next(d["processed"] for d in diag if d["source_lost"] >= 1)
assert at_loss >= 10, f"only {at_loss} frames before the camera was pulled"
after = last["processed"] - at_loss
assert after >= 20, f"only {after} frames after the camera came back: {last}"
logs = [t for _, t in m["logs"]]
assert any("camera lost" in t for t in logs), logs
assert any("camera back after" in t for t in logs), logs
# The camera stayed away long enough for reopening it to fail at least once.
assert any("reconnect failed" in t for t in logs), logs
assert m["topics"].get("/irfront/burst/summary", 0) >= 3, m["topics"]
# Burst start times keep increasing across the outage (the camera's clock restarted).
t = [b[2] for b in m["summary_burst"]]
assert all(b > a for a, b in zip(t, t[1:])), t
assert max(b - a for a, b in zip(t, t[1:])) >= 5.0, f"no outage-sized gap in {t}"
print(f"aravis fake camera loss: {at_loss} frames before, {after} after the reconnect; "
      f"{last['source_lost']} outage(s), {last['source_reconnects']} reconnect(s)")
PY
