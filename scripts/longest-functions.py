#!/usr/bin/env python3
"""Lists the longest Rust functions in crates/, src/ and tools/ (lines from `fn` to its closing
brace), longest first: `scripts/longest-functions.py [N] [--max LINES]`. With --max it exits 1
when a function outside tests/ is longer (scripts/test.sh prints the top 10)."""
import os, re, sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FN = re.compile(r"^\s*(pub(\([^)]*\))?\s+)?((const|async|unsafe|extern\s+\"[^\"]*\")\s+)*fn\s+(\w+)")


def strip(line, state):
    """The line without strings, chars and comments; `state` carries block comments."""
    out, i = [], 0
    while i < len(line):
        if state["block"]:
            j = line.find("*/", i)
            if j < 0:
                return "".join(out)
            state["block"], i = False, j + 2
            continue
        c = line[i]
        if line.startswith("//", i):
            break
        if line.startswith("/*", i):
            state["block"], i = True, i + 2
            continue
        if c == '"':
            j = i + 1
            while j < len(line) and line[j] != '"':
                j += 2 if line[j] == "\\" else 1
            i = j + 1
            continue
        if c == "'" and re.match(r"'(\\.|[^\\'])'", line[i:]):
            i += len(re.match(r"'(\\.|[^\\'])'", line[i:]).group(0))
            continue
        out.append(c)
        i += 1
    return "".join(out)


def functions(path):
    lines = open(path, encoding="utf-8").read().splitlines()
    state = {"block": False}
    clean = [strip(l, state) for l in lines]
    found = []
    for i, l in enumerate(lines):
        m = FN.match(l)
        if not m:
            continue
        depth, started = 0, False
        for j in range(i, len(clean)):
            if not started and ";" in clean[j] and "{" not in clean[j]:
                break  # a declaration without a body
            depth += clean[j].count("{") - clean[j].count("}")
            started = started or "{" in clean[j]
            if started and depth <= 0:
                found.append((j - i + 1, os.path.relpath(path, ROOT), i + 1, m.group(5)))
                break
    return found


def main():
    args = sys.argv[1:]
    limit = None
    if "--max" in args:
        k = args.index("--max")
        limit = int(args[k + 1])
        del args[k:k + 2]
    n = int(args[0]) if args else 10
    rows = []
    for top in ("crates", "src", "tools"):
        for d, _, files in os.walk(os.path.join(ROOT, top)):
            if "/target" in d:
                continue
            rows += [r for f in files if f.endswith(".rs") for r in functions(os.path.join(d, f))]
    rows.sort(reverse=True)
    for length, path, line, name in rows[:n]:
        print(f"{length:5d}  {path}:{line}  {name}")
    if limit is not None:
        over = [r for r in rows if r[0] > limit and "/tests/" not in r[1]]
        if over:
            print(f"{len(over)} function(s) over {limit} lines", file=sys.stderr)
            sys.exit(1)


main()
