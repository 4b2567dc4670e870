#!/bin/bash
# Start-up of the tools as a user times it: whole processes of --help, --version, --print-config
# and a usage error, REPEAT runs each (hyperfine, alternating the binaries of BIN and, when given,
# OLD_BIN), median wall time and mean CPU time (user + system), and the load average.
# Usage: benchmarks/startup/run.sh BIN_DIR (e.g. build/release/bin) [OLD_BIN] [REPEAT=20]
set -euo pipefail
BIN=$(cd "$1" && pwd)
OLD=${2:-}
REPEAT=${3:-20}
OUT=$(mktemp -d)
cmds=()
for b in "$BIN" ${OLD:+"$OLD"}; do
  cmds+=("$b/cg-md --help" "$b/cg-md --version" "$b/cg-md --set run.no_such_key=1" "$b/cg-density --help"
         "$b/cg-density --print-config" "$b/cg-density --no-such-option" "$b/cg-pd --help" "$b/cg-dispersion --help")
done
hyperfine -N -i -w 3 -r "$REPEAT" --export-json "$OUT/h.json" "${cmds[@]}" > /dev/null 2>&1
/usr/bin/python3 - "$OUT/h.json" <<'PY'
import json, statistics, sys
r = json.load(open(sys.argv[1]))["results"]
print("| command | median wall (ms) | mean CPU user+sys (ms) |")
print("|---|---|---|")
for x in r:
    print(f"| `{x['command']}` | {1e3 * statistics.median(x['times']):.1f} | {1e3 * (x['user'] + x['system']):.1f} |")
PY
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
rm -rf "$OUT"
