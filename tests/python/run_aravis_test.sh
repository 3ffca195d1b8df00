#!/bin/sh
# Runs irfront against Aravis's fake GigE Vision camera inside a private network
# namespace that has only `lo` (Aravis discovery broadcasts on every interface; tests
# may only use loopback). Needs root, iproute2, aravis-tools, and a build with
# `--features aravis`. Usage: tests/python/run_aravis_test.sh [path/to/irfront]
set -eu
IRFRONT=${1:-target/debug/irfront}
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
cat > "$DIR/rig.toml" <<TOML
[camera]
width = 128
height = 96
fx = 300.0
fy = 300.0
cx = 63.5
cy = 47.5
[model]
chord_mm = 1000.0
le_x0_mm = 0.0
le_dxdz = 0.0
[[fiducial]]
corners_mm = [[100.0, 0.0, 100.0], [140.0, 0.0, 100.0], [140.0, 0.0, 140.0], [100.0, 0.0, 140.0]]
[[fiducial]]
corners_mm = [[100.0, 0.0, -140.0], [140.0, 0.0, -140.0], [140.0, 0.0, -100.0], [100.0, 0.0, -100.0]]
[[fiducial]]
corners_mm = [[800.0, 0.0, -20.0], [840.0, 0.0, -20.0], [840.0, 0.0, 20.0], [800.0, 0.0, 20.0]]
[grid]
x_min_mm = 200.0
x_max_mm = 600.0
z_min_mm = -100.0
z_max_mm = 100.0
pitch_mm = 10.0
TOML
cat > "$DIR/flight.toml" <<TOML
rig = "$DIR/rig.toml"
[source]
kind = "aravis"
device_id = "Aravis-Fake-GV01"
pixel_format = "mono16"
trigger = "free"
fps = 20
[calibration]
identity = true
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
