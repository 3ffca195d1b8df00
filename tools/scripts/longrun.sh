#!/usr/bin/env bash
# Long unattended run: `irfront run` against Aravis's fake GigE Vision camera for hours,
# MAVLink on a socat pty pair with a pymavlink ground on the other end, the link pulled
# (socat SIGKILLed) and restored on a schedule. Every SAMPLE_S seconds one CSV row:
# resident set, the run's counters (from the newest MCAP's last /irfront/diagnostics)
# and what the ground has received.
#
#   tools/scripts/longrun.sh [HOURS] [OUTDIR]
#
# Needs root (private network namespace: Aravis discovery broadcasts on every
# interface), iproute2, socat, aravis-tools, pymavlink, the Python mcap reader, and
# `irfront` built with `--features aravis` (IRFRONT=path, default: built here into
# $CARGO_TARGET_DIR or target/). Settings (environment):
#   FPS (10) SENSOR (320x256) FPB frames per burst (20) SAMPLE_S (60)
#   LINK_EVERY_S (600) LINK_DOWN_S (15): link loss injection; LINK_EVERY_S=0 disables it
#   DROP_EVERY (25): a radio that loses packets while both ports stay up — the relay
#     tests/python/mangle_relay.py drops the first transmission of every DROP_EVERY-th
#     burst group; the ground must ask for it again. 0: a plain pty pair.
# Output in OUTDIR (default /tmp/irfront-longrun-<date>): longrun.csv, summary.txt,
# irfront.stderr, ground.json, mcap/.
set -euo pipefail

HOURS=${1:-2}
OUT=${2:-/tmp/irfront-longrun-$(date -u +%Y%m%dT%H%M%S)}
FPS=${FPS:-10}
SENSOR=${SENSOR:-320x256}
FPB=${FPB:-20}
SAMPLE_S=${SAMPLE_S:-60}
LINK_EVERY_S=${LINK_EVERY_S:-600}
LINK_DOWN_S=${LINK_DOWN_S:-15}
DROP_EVERY=${DROP_EVERY:-25}
W=${SENSOR%x*}
H=${SENSOR#*x}
ROOT=$(cd "$(dirname "$0")/../.." && pwd)

if [ -z "${IRFRONT:-}" ]; then
  (cd "$ROOT" && nice -n 10 cargo build -q -p irfront --features aravis --bin irfront)
  IRFRONT=${CARGO_TARGET_DIR:-$ROOT/target}/debug/irfront
fi
mkdir -p "$OUT/mcap"
OUT=$(cd "$OUT" && pwd)
# A private copy: a rebuild during the run must not swap the binary under it.
cp "$IRFRONT" "$OUT/irfront"
cp "$ROOT/tests/python/mangle_relay.py" "$OUT/relay.py"

. "$ROOT/tools/scripts/fake_camera.sh"
fake_camera_rig "$W" "$H" 600.0 5.0 > "$OUT/rig.toml"
{ echo "rig = \"$OUT/rig.toml\""; fake_camera_source "$FPS"; cat <<TOML
[mcap]
dir = "$OUT/mcap"
rotate_s = 300
flush_s = 1.0
[telemetry]
serial = "$OUT/air"
baud = 57600
[bursts]
mode = "frames"
frames_per_burst = $FPB
[freestream]
kind = "fixed"
value_c = 10.0
TOML
} > "$OUT/flight.toml"

# The ground: reopens the pty whenever it vanishes; asks irfront again for the bursts it
# missed (as irfront-ground does: MAV_CMD_REQUEST_MESSAGE 251 with param2 the burst id,
# after a 2 s grace, every 3 s, three tries); rewrites ground.json every 2 s.
cat > "$OUT/ground.py" <<'PY'
import json, os, sys, time
os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil
dev, out = sys.argv[1], sys.argv[2]
GRACE, RETRY, TRIES, PER_ROUND, AIR_HISTORY = 2.0, 3.0, 3, 4, 256
seen = {"heartbeats": 0, "xtr_xc": 0, "xtr_unc": 0, "statustext": [], "reopens": 0,
        "max_hb_gap_s": 0.0, "hb_gaps_over_3s": 0, "bursts_distinct": 0, "bursts_late": 0,
        "watchdog_reopens": 0, "requests": 0, "recovered": 0, "given_up": 0,
        "duplicates": 0, "missing": 0}
# Burst ids seen (XTR_BURST), and the highest so far: an id below it arrived late (sent
# from irfront's backlog after a link outage, or asked for again).
ids, keys, top = set(), set(), None
missing = {}  # burst id -> [tries, next ask time]
target = None
last_hb, last_dump, m, last_rx, last_ask = None, 0.0, None, None, 0.0
def ahead_to(newest, inclusive):
    global top
    frm = newest if top is None else top + 1
    to = newest if inclusive else newest - 1
    keep = max(frm, to - AIR_HISTORY + 1)
    seen["given_up"] += max(0, keep - frm)
    for i in range(keep, to + 1):
        missing.setdefault(i, [0, time.time() + GRACE])
    top = newest if top is None else max(top, newest)
while True:
    now = time.time()
    if now - last_dump > 2:
        seen["missing"] = len(missing)
        tmp = out + ".tmp"
        with open(tmp, "w") as f:
            json.dump(seen, f)
        os.replace(tmp, out)
        last_dump = now
    if m is None:
        try:
            m = mavutil.mavlink_connection(dev, baud=57600, source_system=255,
                                           source_component=190)
        except Exception:
            time.sleep(0.5)
            continue
    if (target is not None and last_hb is not None and now - last_hb < 3
            and now - last_ask > 0.5):
        last_ask = now
        asked = 0
        for i in sorted(missing):
            tries, nxt = missing[i]
            if nxt > now:
                continue
            if tries >= TRIES:
                del missing[i]
                seen["given_up"] += 1
                continue
            if asked >= PER_ROUND:
                continue
            try:
                m.mav.command_long_send(target[0], target[1],
                                        mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE, 0,
                                        251, i, 0, 0, 0, 0, 0)
            except Exception:
                break
            missing[i] = [tries + 1, now + RETRY]
            asked += 1
            seen["requests"] += 1
    try:
        msg = m.recv_match(blocking=True, timeout=0.5)
    except Exception:
        try:
            m.close()
        except Exception:
            pass
        m = None
        seen["reopens"] += 1
        time.sleep(0.5)
        continue
    if msg is None:
        # A ground station's watchdog: irfront beats at 1 Hz, so 3 s of silence means
        # this end holds a dead pty (socat SIGKILLed leaves its link pointing at a pty
        # that may be reused) while the air side is back: reopen.
        if last_rx is not None and time.time() - last_rx > 3:
            try:
                m.close()
            except Exception:
                pass
            m, last_rx = None, None
            seen["watchdog_reopens"] += 1
        continue
    last_rx = time.time()
    t = msg.get_type()
    if t == "HEARTBEAT" and msg.get_srcComponent() == 100:
        seen["heartbeats"] += 1
        now = time.time()
        target = (msg.get_srcSystem(), msg.get_srcComponent())
        if last_hb is not None:
            gap = now - last_hb
            seen["max_hb_gap_s"] = max(seen["max_hb_gap_s"], gap)
            if gap > 3:
                seen["hb_gaps_over_3s"] += 1
        last_hb = now
        # custom_mode: the newest burst id closed plus one; ahead of what arrived means
        # the last bursts were lost on the way.
        mode = msg.custom_mode
        if mode > 0:
            if top is None:
                top = mode - 2
            if mode - 1 > top:
                ahead_to(mode - 1, True)
    elif t == "NAMED_VALUE_FLOAT":
        name = msg.name if isinstance(msg.name, str) else msg.name.decode()
        name = name.rstrip("\x00")
        if name == "XTR_BURST":
            b = int(msg.value)
            key = (b, msg.time_boot_ms)
            if key in keys:
                seen["duplicates"] += 1
                continue
            keys.add(key)
            if b in missing:
                del missing[b]
                seen["recovered"] += 1
            elif top is None or b > top:
                ahead_to(b, False)
            if b not in ids:
                ids.add(b)
                seen["bursts_distinct"] = len(ids)
                if b < top:
                    seen["bursts_late"] += 1
        elif name == "XTR_XC":
            seen["xtr_xc"] += 1
        elif name == "XTR_UNC":
            seen["xtr_unc"] += 1
    elif t == "STATUSTEXT":
        seen["statustext"] = (seen["statustext"] + [msg.text])[-20:]
PY

# Newest MCAP's last diagnostics + burst summaries in all files (one JSON line).
cat > "$OUT/sample.py" <<'PY'
import glob, json, os, sys
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.records import Channel, Chunk, Message
def scan(path, want_diag):
    ch, bursts, diag = {}, [], None
    def rec(r):
        nonlocal diag
        if isinstance(r, Channel):
            ch[r.id] = r.topic
        elif isinstance(r, Message):
            topic = ch.get(r.channel_id)
            if topic == "/irfront/burst/summary":
                bursts.append(json.loads(r.data)["burst"])
            elif want_diag and topic == "/irfront/diagnostics":
                diag = json.loads(r.data)
    try:
        with open(path, "rb") as f:
            for r in StreamReader(f, skip_magic=False, emit_chunks=True).records:
                if isinstance(r, Chunk):
                    for i in breakup_chunk(r):
                        rec(i)
                else:
                    rec(r)
    except Exception:
        pass  # the open file ends in a torn record
    return bursts, diag
cache_path = sys.argv[2]
cache = json.load(open(cache_path)) if os.path.exists(cache_path) else {}
files = sorted(glob.glob(os.path.join(sys.argv[1], "*.mcap")))
bursts, diag = [], None
for i, p in enumerate(files):
    newest = i == len(files) - 1
    if not newest and p in cache:
        b = cache[p]
    else:
        b, d = scan(p, newest)
        if newest:
            diag = d
        else:
            cache[p] = b
    bursts += b
json.dump(cache, open(cache_path, "w"))
print(json.dumps({"bursts_in_mcap": len(bursts), "distinct": len(set(bursts)),
                  "in_order": all(b > a for a, b in zip(bursts, bursts[1:])),
                  "files": len(files), "diag": diag or {}}))
PY

# Inside the namespace: camera, link, ground, irfront, the schedule.
cat > "$OUT/inside.sh" <<'SH'
set -u
OUT=$1 SECS=$2 SAMPLE_S=$3 LINK_EVERY_S=$4 LINK_DOWN_S=$5 DROP_EVERY=$6
ip link set lo up
arv-fake-gv-camera-0.8 -i 127.0.0.1 >"$OUT/camera.log" 2>&1 &
CAM=$!
LINKS=0
RELAY=
if [ "$DROP_EVERY" -gt 0 ]; then
  # The radio's ground half stays; the air half (socat + relay) is what a pull kills.
  socat pty,raw,echo=0,link="$OUT/relay_out" pty,raw,echo=0,link="$OUT/ground" 2>>"$OUT/socat.log" &
  SOCAT_G=$!
  sleep 0.5
fi
link_up() {
  LINKS=$((LINKS + 1))
  if [ "$DROP_EVERY" -gt 0 ]; then
    socat pty,raw,echo=0,link="$OUT/air" pty,raw,echo=0,link="$OUT/relay_in" 2>>"$OUT/socat.log" &
    SOCAT=$!
    sleep 0.5
    python3 "$OUT/relay.py" "$OUT/relay_in" "$OUT/relay_out" --drop-every "$DROP_EVERY" \
      --timeout 1e9 --stats "$OUT/relay-$LINKS.json" >/dev/null 2>>"$OUT/relay.log" &
    RELAY=$!
  else
    socat pty,raw,echo=0,link="$OUT/air" pty,raw,echo=0,link="$OUT/ground" 2>>"$OUT/socat.log" &
    SOCAT=$!
  fi
}
link_up
sleep 1
python3 "$OUT/ground.py" "$OUT/ground" "$OUT/ground.json" 2>"$OUT/ground.stderr" &
GROUND=$!
"$OUT/irfront" run --config "$OUT/flight.toml" >"$OUT/irfront.stdout" 2>"$OUT/irfront.stderr" &
IRF=$!
echo "t_s,rss_kb,acquired,processed,dropped,corrupt,bursts,bursts_in_mcap,bursts_on_link,heartbeats,link_errors,link_reconnects,mav_unsent,link_pulls,sink_errors,mcap_files,stderr_lines" >"$OUT/longrun.csv"
T0=$(date +%s)
next_pull=$LINK_EVERY_S
pulls=0
while :; do
  sleep "$SAMPLE_S"
  now=$(( $(date +%s) - T0 ))
  kill -0 $IRF 2>/dev/null || { echo "irfront exited early" >>"$OUT/summary.txt"; break; }
  if [ "$LINK_EVERY_S" -gt 0 ] && [ "$now" -ge "$next_pull" ]; then
    kill -KILL $SOCAT; wait $SOCAT 2>/dev/null
    [ -n "$RELAY" ] && { kill -KILL $RELAY; wait $RELAY 2>/dev/null; }
    sleep "$LINK_DOWN_S"
    link_up
    pulls=$((pulls + 1))
    next_pull=$(( now + LINK_EVERY_S ))
    now=$(( $(date +%s) - T0 ))
  fi
  rss=$(awk '/^VmRSS/ {print $2}' /proc/$IRF/status)
  s=$(python3 "$OUT/sample.py" "$OUT/mcap" "$OUT/sample-cache.json")
  python3 - "$s" "$OUT/ground.json" "$now" "$rss" "$pulls" "$(wc -l <"$OUT/irfront.stderr")" >>"$OUT/longrun.csv" <<'PY'
import json, sys
s = json.loads(sys.argv[1]); d = s["diag"]
try:
    g = json.load(open(sys.argv[2]))
except Exception:
    g = {}
k = lambda n: d.get(n, "")
print(",".join(str(v) for v in [sys.argv[3], sys.argv[4], k("acquired"), k("processed"),
      k("dropped"), k("corrupt"), k("bursts"), s["bursts_in_mcap"], g.get("bursts_distinct", g.get("xtr_xc", "")),
      g.get("heartbeats", ""), k("link_errors"), k("link_reconnects"), k("mav_unsent"),
      sys.argv[5], k("sink_errors"), s["files"], sys.argv[6]]))
PY
  [ "$now" -ge "$SECS" ] && break
done
kill -TERM $IRF 2>/dev/null; wait $IRF; echo "irfront exit status $?" >>"$OUT/summary.txt"
sleep 3
kill $GROUND $SOCAT $CAM $RELAY ${SOCAT_G:-} 2>/dev/null
wait 2>/dev/null
SH

SECS=$(python3 -c "print(int(float('$HOURS') * 3600))")
echo "longrun: $HOURS h into $OUT (fps $FPS, ${W}x${H}, $FPB frames per burst; link pulled ${LINK_DOWN_S} s every ${LINK_EVERY_S} s; radio loses every ${DROP_EVERY}th burst group: 0 = never)"
: >"$OUT/summary.txt"
unshare -n bash "$OUT/inside.sh" "$OUT" "$SECS" "$SAMPLE_S" "$LINK_EVERY_S" "$LINK_DOWN_S" "$DROP_EVERY"

# Final figures: every burst in the MCAP, in order; the link's share; RSS after warm-up.
python3 "$OUT/sample.py" "$OUT/mcap" "$OUT/sample-cache.json" >"$OUT/final.json"
python3 - "$OUT" <<'PY' | tee -a "$OUT/summary.txt"
import csv, json, sys
out = sys.argv[1]
rows = list(csv.DictReader(open(f"{out}/longrun.csv")))
fin = json.load(open(f"{out}/final.json"))
g = json.load(open(f"{out}/ground.json"))
d = fin["diag"]
rss = [int(r["rss_kb"]) for r in rows if r["rss_kb"]]
warm = rss[len(rss) // 4:] if len(rss) >= 4 else rss
hours = int(rows[-1]["t_s"]) / 3600 if rows else 0
print(f"duration {hours:.2f} h, {len(rows)} samples")
if rss:
    print(f"RSS: first {rss[0]} KiB, after warm-up min {min(warm)} max {max(warm)} KiB, last {rss[-1]} KiB")
print(f"frames acquired {d.get('acquired')} processed {d.get('processed')} dropped {d.get('dropped')} corrupt {d.get('corrupt')}")
print(f"bursts closed {d.get('bursts')}, in the MCAP {fin['bursts_in_mcap']} ({fin['distinct']} distinct, in order: {fin['in_order']}) over {fin['files']} files")
print(f"on the link: {g.get('bursts_distinct')} distinct bursts ({g.get('bursts_late')} late: backlog or asked for; "
      f"{g.get('requests')} requests, {g.get('recovered')} recovered, {g.get('given_up')} given up, {g.get('missing')} missing at the end, {g.get('duplicates')} duplicates), {g.get('xtr_xc')} XTR_XC, {g.get('heartbeats')} heartbeats; link pulled {rows[-1]['link_pulls'] if rows else 0} times, "
      f"link_errors {d.get('link_errors')} link_reconnects {d.get('link_reconnects')} mav_unsent {d.get('mav_unsent')}; "
      f"ground reopened {g.get('reopens')} times, max heartbeat gap {g.get('max_hb_gap_s', 0):.1f} s")
import glob
relay = [json.load(open(p)) for p in sorted(glob.glob(f"{out}/relay-*.json"))]
if relay:
    print(f"radio: {sum(len(r['groups_dropped']) for r in relay)} burst groups lost on the way (first transmission), {sum(r['back'] for r in relay)} bytes of requests carried back")
print(f"air side: bursts_resent {d.get('bursts_resent')} bursts_unsent {d.get('bursts_unsent')} bursts_requested {d.get('bursts_requested')} bursts_request_unknown {d.get('bursts_request_unknown')}")
print(f"sink_errors {d.get('sink_errors')}, stderr lines {rows[-1]['stderr_lines'] if rows else '?'}")
PY
