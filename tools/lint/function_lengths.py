#!/usr/bin/env python3
"""Lists the functions of libcg/src longer than a limit (default 80 lines), for the house rule
"a function fits on a screen or says why not".

The tree is clang-formatted (Google style, namespaces not indented), so a free function or an
out-of-class member definition starts at column 0 with a line that ends in '{' (or whose
signature continues to such a line) and ends at the next '}' in column 0. A function that must
be long says why in a comment `// long-function: <reason>` on one of the 3 lines above it.

  tools/lint/function_lengths.py [--limit N] [--check] [paths...]
--check exits 1 when an unexplained function exceeds the limit (the suite runs it).
"""
import argparse
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
NOT_FUNCTION = re.compile(r"^(namespace|struct|class|union|enum|extern|template\s*<[^>]*>\s*(struct|class))\b")


def functions(path):
    lines = path.read_text().splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if line and not line[0].isspace() and not line.startswith(("//", "#", "}")) and not NOT_FUNCTION.match(line):
            # The signature may span lines: find the line that opens the body.
            j = i
            while j < len(lines) and not lines[j].rstrip().endswith("{") and not lines[j].rstrip().endswith(";"):
                j += 1
            if j < len(lines) and lines[j].rstrip().endswith("{") and "=" not in line.split("(")[0]:
                k = j + 1
                while k < len(lines) and not lines[k].startswith("}"):
                    k += 1
                why = any("long-function:" in lines[m] for m in range(max(0, i - 3), i))
                yield i + 1, k - j - 1, line.strip(), why
                i = k
        i += 1


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--limit", type=int, default=80)
    ap.add_argument("--check", action="store_true")
    ap.add_argument("paths", nargs="*", default=[str(ROOT / "libcg" / "src")])
    a = ap.parse_args()
    files = []
    for p in map(pathlib.Path, a.paths):
        files += sorted(p.rglob("*.cpp")) if p.is_dir() else [p]
    bad = 0
    for f in files:
        for line, n, sig, why in functions(f):
            if n > a.limit:
                rel = f.resolve().relative_to(ROOT)
                print(f"{rel}:{line}: {n} lines{' (says why)' if why else ''}: {sig[:90]}")
                bad += not why
    if a.check and bad:
        print(f"function_lengths: {bad} function(s) over {a.limit} lines without a `// long-function:` reason",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
