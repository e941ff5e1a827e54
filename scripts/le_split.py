#!/usr/bin/env python3
"""Split the orthogonal LE@50 of a `deeplsd eval` run by how many matches each pair has.

LE@50 averages each pair's 50 best matches, or all of them when the pair has fewer, then averages
over pairs; a pair with few matches counts every match up to 5 px. This prints, per table of
OUT/eval.json and per detector, the mean over all pairs, over the pairs where every detector of
the run has at least 50 matches, over the others, and LE@10 (the 10 best matches).

Usage: python3 scripts/le_split.py OUT/eval.json   (standard library only)
"""
import json
import sys


def mean(values):
    values = [v for v in values if v is not None]
    return sum(values) / len(values) if values else float("nan")


def main(path):
    with open(path) as f:
        report = json.load(f)
    for table in report["line_detection"]:
        pairs = {name: d["pairs"] for name, d in table["detectors"].items()}
        names = list(pairs)
        n = len(pairs[names[0]])
        full = [i for i in range(n) if all(pairs[d][i]["n_matches"]["orth"] >= 50 for d in names)]
        few = [i for i in range(n) if i not in full]
        print(f"{table['dataset']}/{table['variant']}: {len(full)} pairs where every detector has "
              f">=50 matches, {len(few)} others")
        for d in names:
            le = lambda idx, k=2: mean(pairs[d][i]["orth_loc_error"][k] for i in idx)
            print(f"   {d:22s} all {le(range(n)):.3f}  >=50: {le(full):.3f}  others: {le(few):.3f}"
                  f"   LE@10 all {le(range(n), 0):.3f}")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
