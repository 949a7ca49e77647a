#!/usr/bin/env python3
"""Expected figures: tests/expected/NAME.toml is what the tests compare with, docs/results/NAME.md
what a reader sees, both from one measurement.

  expected.py publish NAME TABLE COMMAND
                                     a benchmark's markdown table (file TABLE) into
                                     docs/results/NAME.md, stamped, and tests/expected/NAME.toml
  expected.py to-md NAME             tests/expected/NAME.toml -> the table in docs/results/NAME.md
                                     (for the figures a test writes: mitsuba)
  expected.py check                  every docs/results/NAME.md table matches its TOML (CI)

A cell "12.3%" is stored as the fraction 0.123, a number as a number, anything else as a string.
Each TOML starts with [source]: the commit, the hardware and the command that measured it.
"""
import os, re, subprocess, sys, tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
START, END = "<!-- table -->", "<!-- /table -->"


def slug(h):
    return re.sub(r"[^a-z0-9]+", "_", h.lower()).strip("_") or "status"


def cell_value(c):
    if re.fullmatch(r"-?\d+", c):
        return int(c)
    if re.fullmatch(r"-?\d+\.\d+", c):
        return float(c)
    if re.fullmatch(r"-?\d+(\.\d+)?%", c):
        return round(float(c[:-1]) / 100, 8)
    return c


def cell_text(v, pct):
    if pct and isinstance(v, float):
        return f"{100 * v:.2f}%"
    return str(v)


def toml_value(v):
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return repr(v)


def table_of(md_path):
    text = open(md_path).read()
    if START not in text:
        sys.exit(f"{md_path}: no {START} ... {END} block")
    block = text.split(START)[1].split(END)[0]
    lines = [l for l in block.strip().splitlines() if l.startswith("|")]
    head = [c.strip() for c in lines[0].strip().strip("|").split("|")]
    rows = [[c.strip() for c in l.strip().strip("|").split("|")] for l in lines[2:]]
    return text, head, rows


def git_commit():
    try:
        return subprocess.check_output(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], text=True).strip()
    except Exception:
        return "unknown"


def hardware():
    model = "unknown CPU"
    try:
        for l in open("/proc/cpuinfo"):
            if l.startswith("model name"):
                model = l.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} logical cores"


def from_md(name, command):
    md = os.path.join(ROOT, "docs/results", f"{name}.md")
    _, head, rows = table_of(md)
    keys = [slug(h) for h in head]
    out = [f"# The table of docs/results/{name}.md as data: what the tests compare with.\n",
           f"# Written by scripts/expected.py publish {name} (called by the script that measures it).\n",
           "[source]\n", f"commit = {toml_value(git_commit())}\n", f"hardware = {toml_value(hardware())}\n",
           f"command = {toml_value(command)}\n", f"columns = [{', '.join(toml_value(h) for h in head)}]\n"]
    for r in rows:
        out.append("\n[[row]]\n")
        for k, c in zip(keys, r):
            out.append(f"{k} = {toml_value(cell_value(c))}\n")
    path = os.path.join(ROOT, "tests/expected", f"{name}.toml")
    tmp = path + ".tmp"
    open(tmp, "w").write("".join(out))
    os.replace(tmp, path)


def md_table(data):
    head = data["source"].get("columns") or list(data["row"][0].keys())
    keys = [slug(h) for h in head]
    pct = {k for k in keys if any(isinstance(r.get(k), float) and k in data["source"].get("percent", []) for r in data["row"])}
    lines = ["| " + " | ".join(head) + " |", "| " + " | ".join("---" for _ in head) + " |"]
    for r in data["row"]:
        lines.append("| " + " | ".join(cell_text(r.get(k, ""), k in pct) for k in keys) + " |")
    return "\n".join(lines)


def load(name):
    with open(os.path.join(ROOT, "tests/expected", f"{name}.toml"), "rb") as f:
        return tomllib.load(f)


def to_md(name):
    data = load(name)
    md = os.path.join(ROOT, "docs/results", f"{name}.md")
    text = open(md).read()
    before, rest = text.split(START)
    after = rest.split(END)[1]
    s = data["source"]
    stamp = f"Measured at commit `{s['commit']}` on {s['hardware']} by `{s['command']}`."
    before = re.sub(r"Measured at commit `[^`]*` on .*? by `[^`]*`\.", stamp, before)
    tmp = md + ".tmp"
    open(tmp, "w").write(before + START + "\n" + md_table(data) + "\n" + END + after)
    os.replace(tmp, md)


def publish(name, table_file, command):
    md = os.path.join(ROOT, "docs/results", f"{name}.md")
    text = open(md).read()
    before, rest = text.split(START)
    after = rest.split(END)[1]
    table = "\n".join(l for l in open(table_file).read().splitlines() if l.startswith("|"))
    stamp = f"Measured at commit `{git_commit()}` on {hardware()} by `{command}`."
    before = re.sub(r"Measured at commit `[^`]*` on .*? by `[^`]*`\.", stamp, before)
    tmp = md + ".tmp"
    open(tmp, "w").write(before + START + "\n" + table + "\n" + END + after)
    os.replace(tmp, md)
    from_md(name, command)


def check():
    bad = 0
    for f in sorted(os.listdir(os.path.join(ROOT, "tests/expected"))):
        name = f[:-5]
        md = os.path.join(ROOT, "docs/results", f"{name}.md")
        if not f.endswith(".toml") or not os.path.exists(md):
            continue
        _, head, rows = table_of(md)
        data = load(name)
        keys = [slug(h) for h in head]
        want = [[cell_value(c) for c in r] for r in rows]
        got = [[r.get(k, "") for k in keys] for r in data["row"]]
        if want != got:
            print(f"docs/results/{name}.md does not match tests/expected/{name}.toml "
                  f"(run scripts/expected.py to-md {name})", file=sys.stderr)
            bad += 1
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    verb = sys.argv[1] if len(sys.argv) > 1 else ""
    if verb == "publish" and len(sys.argv) == 5:
        publish(sys.argv[2], sys.argv[3], sys.argv[4])
    elif verb == "to-md" and len(sys.argv) == 3:
        to_md(sys.argv[2])
    elif verb == "check":
        check()
    else:
        sys.exit(__doc__)
