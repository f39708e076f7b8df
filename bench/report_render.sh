#!/usr/bin/env bash
# Issue 14's speed target for the report, a timed CLI run (not a unit test): how long headless
# Chromium takes to load DIR/report.html (the page's own load time by Chromium's clock, and the
# wall time with the browser's start), and the file's size; then the same browser start with a
# blank page, so that the report's own share is the difference. Target: under 2 s for the
# school floor, at most 5 MB.
#   bench/report_render.sh DIR [runs]      e.g. after: build/apps/tlsbim demo --scene school-floor --out DIR
set -euo pipefail
dir=${1:?usage: bench/report_render.sh DIR [runs]}
runs=${2:-3}
report="$(cd "$dir" && pwd)/report.html"
[[ -f "$report" ]] || { echo "report_render: no $report (run tlsbim model or tlsbim report first)" >&2; exit 1; }
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
awk -v b="$(stat -c %s "$report")" 'BEGIN { printf "report.html: %.2f MB\n", b / 1e6 }'
for ((i = 1; i <= runs; ++i)); do
  start=$(date +%s.%N)
  load=$(chromium --headless --no-sandbox --disable-gpu --no-first-run --user-data-dir="$profile" --dump-dom "file://$report" 2> /dev/null |
         grep -o 'data-load-ms="[0-9]*"' | grep -o '[0-9]*')
  end=$(date +%s.%N)
  awk -v i="$i" -v l="${load:-?}" -v s="$start" -v e="$end" 'BEGIN { printf "run %d: loaded in %s ms (Chromium), %.2f s with the browser start\n", i, l, e - s }'
done
blank="$profile/blank.html"
echo '<!doctype html><html><body></body></html>' > "$blank"
for ((i = 1; i <= runs; ++i)); do
  start=$(date +%s.%N)
  chromium --headless --no-sandbox --disable-gpu --no-first-run --user-data-dir="$profile" --dump-dom "file://$blank" > /dev/null 2>&1
  end=$(date +%s.%N)
  awk -v i="$i" -v s="$start" -v e="$end" 'BEGIN { printf "blank page run %d: %.2f s with the browser start\n", i, e - s }'
done
