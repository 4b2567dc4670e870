#!/usr/bin/env bash
# Writes each tool's configuration key table (its --print-keys output) into docs/tools/<tool>.md,
# between the markers <!-- keys:begin FLAG --> and <!-- keys:end -->. The suite checks that the
# docs hold exactly what the tools print (ConfigTables.DocsHoldTheToolsKeyTables).
#   tools/update-key-docs.sh [BIN_DIR]     (default build/release/bin)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-build/release/bin}
update() {  # tool flag
  local doc=docs/tools/$1.md table
  table=$("$bin/$1" "$2")
  /usr/bin/python3 - "$doc" "$2" "$table" <<'PY'
import sys
doc, flag, table = sys.argv[1], sys.argv[2], sys.argv[3] + "\n"
text = open(doc).read()
begin, end = f"<!-- keys:begin {flag} -->\n", "<!-- keys:end -->"
if begin not in text:
    sys.exit(f"{doc}: no '{begin.strip()}' marker: add it where the table belongs")
a = text.index(begin) + len(begin)
b = text.index(end, a)
open(doc, "w").write(text[:a] + table + text[b:])
PY
}
for t in cg-md cg-density cg-body cg-homogenize cg-rescale cg-pd cg-dispersion cg-export; do update $t --print-keys; done
update cg-md --list-import-keys
echo "update-key-docs: docs/tools/*.md updated from $bin"
