"""Reads the fine-tuning study's kept runs and prints what the hand-written part of report.md
quotes: each arm's mean gain per snapshot over seeds, each seed's dip below its own start, and
the preset's goals (docs/training.md, "Fine-tuning options") checked per seed and on the mean
curve.

    python3 docs/results/finetune/goals.py [docs/results/finetune/runs]

Only the standard library; a run counts once its eval.csv holds all seven snapshot rounds.
"""

import collections
import csv
import os
import statistics
import sys

SNAPSHOTS = [0, 1000, 2000, 5000, 10000, 20000, 50000]
LUT_MEAN_PCT = 5.82


def policy_curve(eval_csv):
    """Mean gain (%) of the policy's round at each snapshot, in snapshot order."""
    gains = collections.defaultdict(list)
    with open(eval_csv, newline="") as f:
        for row in csv.DictReader(f):
            if row["controller"] == "policy":
                gains[int(row["snapshot_step"])].append(float(row["gain_pct"]))
    return [statistics.mean(gains[step]) for step in sorted(gains)]


def finished_curves(root):
    """{arm: {seed: curve}} of every finished run (folders `<arm>-<level>-s<seed>`)."""
    curves = collections.defaultdict(dict)
    for name in sorted(os.listdir(root)):
        eval_csv = os.path.join(root, name, "eval.csv")
        if not os.path.isfile(eval_csv):
            continue
        curve = policy_curve(eval_csv)
        if len(curve) == len(SNAPSHOTS):
            arm, _level, seed = name.rsplit("-", 2)
            curves[arm][seed] = curve
    return curves


def mean_std(values):
    values = list(values)
    std = statistics.stdev(values) if len(values) > 1 else 0.0
    return statistics.mean(values), std


def fmt(values):
    mean, std = mean_std(values)
    return f"{mean:+.2f} ± {std:.2f}"


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else "docs/results/finetune/runs"
    curves = finished_curves(root)
    print("| arm | seeds | " + " | ".join(f"{s // 1000}k" if s else "0" for s in SNAPSHOTS) + " | dip below start |")
    print("|---|---|" + "---|" * (len(SNAPSHOTS) + 1))
    for arm, seeds in curves.items():
        columns = [fmt(c[i] for c in seeds.values()) for i in range(len(SNAPSHOTS))]
        below = [c[0] - min(c[1:]) for c in seeds.values()]
        print(f"| `{arm}` | {len(seeds)} | " + " | ".join(columns) + f" | {fmt(below)} |")
    none = curves.get("none", {})
    paper = curves.get("paper", {})
    for arm in ("safe", "safe_wide"):
        if arm not in curves:
            continue
        print(f"\n{arm}:")
        mean_curve = [statistics.mean(c[i] for c in curves[arm].values()) for i in range(len(SNAPSHOTS))]
        for seed, curve in sorted(curves[arm].items()) + [("mean", mean_curve)]:
            below = curve[0] - min(curve[1:])
            line = f"  {seed}: lowest {below:.2f} points below start"
            if seed in none or (seed == "mean" and none):
                reference = none[seed] if seed != "mean" else [
                    statistics.mean(c[i] for c in none.values()) for i in range(len(SNAPSHOTS))
                ]
                margins = [a - b for a, b in zip(curve, reference)]
                line += ", above None by " + " ".join(f"{m:+.2f}" for m in margins)
            if seed in paper or (seed == "mean" and paper):
                final = paper[seed][-1] if seed != "mean" else statistics.mean(c[-1] for c in paper.values())
                line += f", final {curve[-1]:+.2f} vs paper {final:+.2f}"
            line += f", LUT ({LUT_MEAN_PCT:+.2f}) {'reached' if max(curve) >= LUT_MEAN_PCT else 'not reached'}"
            print(line)


if __name__ == "__main__":
    main()
