#!/bin/sh
# A bake's review page in a real browser: bakes a small job with the real binary (two lines that
# render, one with an actor reference and its review sheet, one whose audio path is hostile HTML and
# missing), rebuilds the page with `prosody report`, and checks it in headless Chromium
# (tests/report_page_test.js). The screenshot is left at WORK_DIR/report.png.
#   report_page_test.sh PROSODY_BINARY SOURCE_DIR SHARED_DATA WORK_DIR
set -eu
prosody=$1 src=$2 data=$3 work=$4

command -v chromium > /dev/null || { echo "FAIL: chromium not installed (./setup.sh installs it)"; exit 1; }
command -v npm > /dev/null || { echo "FAIL: npm not installed (./setup.sh installs it)"; exit 1; }
[ -d "$data" ] || { echo "SKIP: shared test data not found: $data"; exit 77; }

# playwright-core drives the system's Chromium; it downloads no browser. One install for the build.
# Pinned: 1.61 is the last that runs on Debian 12's own Node.js 18, which setup.sh installs where a
# machine has no node (1.62 and later need Node 20 and refuse to start on a fresh Debian 12).
playwright=1.61.1
node_dir=$(dirname "$work")/node-playwright-$playwright
mkdir -p "$node_dir"
flock "$node_dir/lock" sh -c "[ -d '$node_dir/node_modules/playwright-core' ] || npm install --silent --no-audit --no-fund --prefix '$node_dir' playwright-core@$playwright" \
  > "$node_dir/install.log" 2>&1 || { echo "FAIL: npm could not install playwright-core"; cat "$node_dir/install.log"; exit 1; }

rm -rf "$work" && mkdir -p "$work"
hostile='<img src=x onerror="window.__alerted=true">'
cat > "$work/job.json" << EOF
{"version": 1, "outDir": "out", "defaults": {"width": 64, "height": 36, "fps": 25, "outputs": ["mp4", "events"]},
 "lines": [
  {"id": "arctic", "audio": "$data/audio/cmu_arctic_aew_a0002_male_en.wav"},
  {"id": "grid", "audio": "$data/video/grid/grid_id2_vcd_swwp2s.mpg", "reference": "$data/video/grid/grid_id2_vcd_swwp2s.mpg",
   "outputs": ["mp4", "events", "sheet"]},
  {"id": "hostile", "audio": "$data/audio/$(printf '%s' "$hostile" | sed 's/"/\\"/g').wav"}
 ]}
EOF
status=0
"$prosody" bake "$work/job.json" -q || status=$?
[ "$status" -eq 66 ] || { echo "FAIL: the bake exited $status, expected 66 (one line's audio is missing)"; exit 1; }
[ -s "$work/out/report.html" ] || { echo "FAIL: the bake wrote no report.html"; exit 1; }
# The page from the manifests alone, as `prosody report` rebuilds it.
cp "$work/out/report.html" "$work/bake-report.html"
"$prosody" report "$work/job.json" > /dev/null || { echo "FAIL: prosody report failed"; exit 1; }
cp "$work/out/report.html" "$work/report.html"

frames() { sed -n 's/.*"frames": *\([0-9]*\).*/\1/p' "$work/out/$1.manifest.json" | head -1; }
cat > "$work/expect.json" << EOF
{"lines": {"arctic": {"status": "done", "frames": $(frames arctic), "fps": 25, "video": true},
           "grid": {"status": "done", "frames": $(frames grid), "fps": 25, "video": true},
           "hostile": {"status": "failed"}},
 "text": "$(printf '%s' "$hostile" | sed 's/"/\\"/g')"}
EOF
for page in bake-report.html report.html; do
  cp "$work/$page" "$work/out/report.html"
  NODE_PATH="$node_dir/node_modules" node "$src/tests/report_page_test.js" "$work/out" "$work/expect.json" "$work/report.png" ||
    { echo "FAIL: $page"; exit 1; }
done
echo "PASS"
