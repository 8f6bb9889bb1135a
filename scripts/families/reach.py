#!/usr/bin/env python3
"""Out of reach or out of tune: every failing sample of every scene family, run again by the
other controllers here (README, "Scene families").

For each family it runs three sweeps on the same samples:
  * the full scheme (the script) and its `paper` variant (the paper's printed choices);
  * `--resolution hqp` (the hierarchy of QPs, layers 2-4 off);
  * `--resolution hqp_layers` (the hierarchy of QPs under layers 2-4, and the HQP alone when
    they stall: the ladder's last rung, README "When the layers stall");
and counts, among the samples where the full scheme fails, those where some other controller
converges (out of tune) and those where none does (out of reach of every controller here).

    cargo build --release
    python3 scripts/families/reach.py [--taskseq target/release/taskseq] [--out DIR]

The sweeps' folders go under --out (default: a temporary folder, removed at the end).
"""

import argparse
import collections
import json
import re
import pathlib
import subprocess
import sys
import tempfile

CONTROLLERS = (("paper", ["--variant", "paper"]), ("hqp", ["--resolution", "hqp"]),
               ("hqp_layers", ["--resolution", "hqp_layers"]))


def sweep(exe, family, args, out):
    cmd = [exe, "sweep", str(family), "--allow-import", "scripts", "--out", str(out), "--force", *args]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    runs = collections.defaultdict(dict)
    with open(out / "samples.jsonl") as f:
        for line in f:
            r = json.loads(line)
            if r["outcome"] != "invalid":  # a start the sweep does not run
                runs[r["variant"]][r["sample"]] = r
    return runs


def paper_variant(family):
    """`paper_law` (the paper's printed choices on the script's own scene) where the
    experiment has one: its `paper` variant arranges the scene for the paper's story."""
    text = pathlib.Path(family).read_text()
    imported = re.search(r'^import "([^"]+)"', text, re.M)
    source = pathlib.Path(family).parent / imported.group(1) if imported else pathlib.Path(family)
    return "paper_law" if "variant paper_law" in source.read_text() else "paper"


def family_row(exe, family, out):
    paper = paper_variant(family)
    first = sweep(exe, family, ["--variant", paper], out / "full")
    full = first["base"]
    others = {"paper": first[paper]}
    for name, args in CONTROLLERS[1:]:
        others[name] = sweep(exe, family, ["--variant", "base", *args], out / name)["base"]
    failing = [s for s, r in full.items() if not r["ok"]]
    by = collections.Counter()
    reached = 0
    for s in failing:
        names = [n for n in others if s in others[n] and others[n][s]["ok"]]
        by.update(names)
        reached += bool(names)
    return len(full), len(full) - len(failing), len(failing), reached, by


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--taskseq", default="target/release/taskseq")
    p.add_argument("--out", type=pathlib.Path)
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = a.out or pathlib.Path(tmp)
        print("| family | full scheme | failing | converged by another (paper / hqp / hqp_layers) | by none |")
        print("|---|---|---|---|---|")
        total = collections.Counter()
        for family in sorted(pathlib.Path("scripts/families").glob("*.task")):
            n, ok, fail, reached, by = family_row(a.taskseq, family, root / family.stem)
            total.update(runs=n, failing=fail, reached=reached)
            shares = " / ".join(str(by[c]) for c, _ in CONTROLLERS)
            print(f"| `{family.stem}` | {ok}/{n} {100 * ok / n:.1f} % | {fail} | {reached} ({shares}) | {fail - reached} |")
        print(f"\n{total['failing']} failing runs of {total['runs']}: {total['reached']} converge under another "
              f"controller, {total['failing'] - total['reached']} under none.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
