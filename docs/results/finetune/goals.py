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
    for arm in ("safe", "safe_wide"):
        if arm in curves:
            print(f"\n{arm}:")
            for seed, curve in sorted(curves[arm].items()):
                print(f"  {seed}: " + goal_line(curve, {k: v[seed] for k, v in curves.items() if seed in v}))
            print("  mean over seeds: " + mean_goal_line(curves, arm))


def goal_line(curve, others):
    """The goals for one curve; `others` holds the same seed's curves of the other arms."""
    line = f"lowest {curve[0] - min(curve[1:]):.2f} points below start"
    if "none" in others:
        margins = [a - b for a, b in zip(curve, others["none"])]
        line += ", above None by " + " ".join(f"{m:+.2f}" for m in margins)
    if "paper" in others:
        line += f", final {curve[-1]:+.2f} vs paper {others['paper'][-1]:+.2f}"
    reached = "reached" if max(curve) >= LUT_MEAN_PCT else "not reached"
    return line + f", LUT ({LUT_MEAN_PCT:+.2f}) {reached}"


def mean_goal_line(curves, arm):
    """The goals for the mean curve of `arm`, each comparison over the seeds both arms have."""
    def mean_curve(name, seeds):
        return [statistics.mean(curves[name][s][i] for s in seeds) for i in range(len(SNAPSHOTS))]

    own = sorted(curves[arm])
    curve = mean_curve(arm, own)
    line = f"(seeds {', '.join(own)}) lowest {curve[0] - min(curve[1:]):.2f} points below start"
    for other in ("none", "paper"):
        common = [s for s in own if s in curves.get(other, {})]
        if not common:
            continue
        mine, theirs = mean_curve(arm, common), mean_curve(other, common)
        if other == "none":
            line += f", above None (seeds {', '.join(common)}) by " + " ".join(
                f"{a - b:+.2f}" for a, b in zip(mine, theirs)
            )
        else:
            line += f", final {mine[-1]:+.2f} vs paper {theirs[-1]:+.2f} (seeds {', '.join(common)})"
    return line

if __name__ == "__main__":
    main()
