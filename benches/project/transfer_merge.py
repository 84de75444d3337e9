"""Merges the tables of a subset run of transfer.sh into transfer-results.md.

usage: transfer_merge.py OLD.md NEW.md > MERGED.md

OLD.md: a full run (benches/project/transfer-results.md); NEW.md: a run of some scenes
(`SCENES="..." OUT_MD=NEW.md benches/project/transfer.sh`). Rows of the scenes NEW.md has replace
OLD.md's (or are added); scenes are ordered as transfer.sh lists them. The summary rows (mean and
min F1 per variant) and the "Default at least ..." line are recomputed from the merged F1 table
(its 3-decimal cells); both command lines are kept, and OLD.md's "## Reading" section is kept as it
was (update it by hand). A merged file says so under its title.
"""
import os
import re
import sys


def scene_list():
    """(names in transfer.sh's order with the default SEEDS "1 2 3", {name: resolution})."""
    src = open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "transfer.sh")).read()
    names = [f"base_s{s}" for s in (1, 2, 3)]
    res = {n: "640x427" for n in names}
    for n, r in re.findall(r'^\s+"([a-z0-9_]+)\|[^|]*\|([0-9]+x[0-9]+)\|', src, re.M):
        names.append(n)
        res[n] = r
    return names, res


def with_resolution(row, res):
    """A settings row of a run before transfer.sh printed the resolution: prefixed with it."""
    cells = row.split("|")
    label = res.replace("x", "×")
    if res != "640x427" and not cells[2].strip().startswith(label):
        cfg = cells[2].strip()
        cells[2] = f" {label}" + ("" if cfg == "defaults" else f"; {cfg}") + " "
    return "|".join(cells)


def parse(path):
    """(title lines, {table key: (header lines, {scene: row})}, warnings {scene: line},
    command line, reading section)."""
    lines = open(path).read().split("\n")
    tables, warn, cmd, reading, head = {}, {}, "", [], []
    key, i = None, 0
    while i < len(lines):
        l = lines[i]
        if l.startswith("## Reading"):
            reading = lines[i:]
            break
        if l.startswith("| scene |"):
            key = l.split("|")[2].strip()
            tables[key] = ([l, lines[i + 1]], {})
            i += 2
            while i < len(lines) and lines[i].startswith("| "):
                tables[key][1][lines[i].split("|")[1].strip()] = lines[i]
                i += 1
            continue
        m = re.match(r"^- ([a-z0-9_]+): ", l)
        if m:
            warn[m.group(1)] = l
        elif l.startswith("Command: "):
            cmd = l
        elif not tables:
            head.append(l)
        i += 1
    return head, tables, warn, cmd, reading


def main():
    old, new = parse(sys.argv[1]), parse(sys.argv[2])
    order, resolution = scene_list()
    have = set(old[1]["default"][1]) | set(new[1]["default"][1])
    names = [n for n in order if n in have] + sorted(have - set(order))
    pick = lambda k, n: new[1][k][1].get(n) or old[1][k][1].get(n)
    out = list(new[0])
    while out and not out[-1].strip():
        out.pop()
    redone = sorted(new[1]["default"][1], key=names.index)
    out.insert(1, "")
    out.insert(2, f"Merged (benches/project/transfer_merge.py): the rows of {', '.join(redone)} from a run "
               f"of those scenes; the other rows from the previous full run (same code for both unless "
               f"the Reading says otherwise).")
    out.append("")
    for key in ["settings", "default"]:
        hdr, _ = new[1][key]
        rows = [pick(key, n) for n in names]
        if key == "settings":
            rows = [with_resolution(r, resolution.get(n, "640x427")) for r, n in zip(rows, names)]
        out += hdr + rows + [""]
        if key == "settings":
            out += ["## F1 / R / P / DR per scene and variant", ""]
            # The explanation paragraph of the F1 table, as the new run printed it.
            src = open(sys.argv[2]).read().split("\n")
            a = src.index("## F1 / R / P / DR per scene and variant") + 2
            b = next(j for j in range(a, len(src)) if src[j].startswith("| scene |"))
            out += src[a:b]
    tags = [c.strip() for c in new[1]["default"][0][0].split("|")[2:-3]]
    f1 = {t: [] for t in tags}
    gaps = []
    for n in names:
        cells = [c.strip() for c in pick("default", n).split("|")[2:-1]]
        for t, c in zip(tags, cells):
            f1[t].append(float(c.split()[0]))
        gaps.append(float(cells[-1]))
    out += ["| summary over scenes | " + " | ".join(tags) + " |", "|---|" + "---|" * len(tags)]
    out.append("| mean F1 | " + " | ".join(f"{sum(v) / len(v):.3f}" for v in f1.values()) + " |")
    out.append("| min F1 | " + " | ".join(f"{min(v):.3f}" for v in f1.values()) + " |")
    out += ["", f"Default at least the best paper/reference row − 0.02 on {sum(g >= -0.02 for g in gaps)} "
            f"of {len(gaps)} scenes (smallest margin {min(gaps):+.3f}).", ""]
    out += ["### Warnings the default run printed (`warnings` of `project --json`)", ""]
    out += [new[2].get(n) or old[2].get(n, f"- {n}: (not recorded)") for n in names]
    out += ["", "### False-positive filters: candidates they remove", ""]
    key = [k for k in new[1] if k not in ("settings", "default")][0]
    out += new[1][key][0] + [pick(key, n) for n in names] + [""]
    out += [f"Previous full run: {old[3]}", "", f"Rows rerun: {new[3]}", ""]
    if old[4]:
        out += old[4]
    print("\n".join(out).rstrip("\n"))


if __name__ == "__main__":
    main()
