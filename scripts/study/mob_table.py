#!/usr/bin/env python3
"""The coordination study's table and plot (docs/COORDINATION.md) from scripts/study/mob.sh outputs.

    python3 scripts/study/mob_table.py OUT.svg NAME=DIR/mob.csv [NAME=DIR/mob.csv ...]

Prints, per set and variant, the markdown table of the doc (totals over the seeds, medians and
ranges per run, runs where every vehicle arrived, collisions) and, against the first variant
(the baseline), how many seeds halved the mob and kept the mission time. Draws OUT.svg: per set,
the mob and the mission time of every run (dots) with the median (bar) of each variant.
"""
import csv
import statistics
import sys
import os
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from usage import check_args  # noqa: E402  (scripts/usage.py)


def load(path):
    return [r for r in csv.DictReader(open(path))]


def num(r, k):
    return float(r[k]) if r[k] != "" else float("nan")


def main():
    check_args(__doc__, 2)
    out_svg = sys.argv[1]
    variants = [a.split("=", 1) for a in sys.argv[2:]]
    data = {name: load(path) for name, path in variants}
    names = [n for n, _ in variants]
    sets = list(dict.fromkeys(r["set"] for r in data[names[0]]))
    print("| set | variant | runs (all arrived) | collisions | inversions | pushed away | time lost at mouths (total s) "
          "| mob per run, median (range) | mob (total) | mission time, median (range) | conflicts (total) "
          "| smallest separation, median |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for s in sets:
        for n in names:
            rs = [r for r in data[n] if r["set"] == s and r["arrived"]]
            full = sum(r["arrived"] == r["agents"] and r["exit"] == "0" for r in rs)
            coll = sum(int(r["vehicle_collisions"]) + int(r["building_collisions"]) for r in rs)
            mob = [num(r, "mob") for r in rs]
            mission = [num(r, "mission_time_s") for r in rs]
            print(f"| {s} | {n} | {len(rs)} ({full}) | {coll} | {sum(int(r['inversions']) for r in rs)} "
                  f"| {sum(int(r['pushed_away']) for r in rs)} | {sum(num(r, 'time_lost_s') for r in rs):.1f} "
                  f"| {statistics.median(mob):.2f} ({min(mob):.2f}–{max(mob):.2f}) | {sum(mob):.1f} "
                  f"| {statistics.median(mission):.1f} s ({min(mission):.1f}–{max(mission):.1f}) "
                  f"| {sum(int(r['conflicts']) for r in rs)} "
                  f"| {statistics.median(num(r, 'min_separation_m') for r in rs):.2f} m |")
    base = names[0]
    print()
    for s in sets:
        b = {r["seed"]: r for r in data[base] if r["set"] == s and r["arrived"]}
        for n in names[1:]:
            rs = {r["seed"]: r for r in data[n] if r["set"] == s and r["arrived"]}
            seeds = sorted(set(b) & set(rs), key=int)
            halved = sum(num(rs[k], "mob") <= 0.5 * num(b[k], "mob") for k in seeds)
            kept = sum(num(rs[k], "mission_time_s") <= num(b[k], "mission_time_s") for k in seeds)
            print(f"{s}, {n} against {base}: mob at most half in {halved} of {len(seeds)} seeds, "
                  f"mission no longer in {kept} of {len(seeds)}")
    draw(out_svg, data, names, sets)


def draw(path, data, names, sets):
    colours = ["#444444", "#1f77b4", "#d62728", "#2ca02c", "#9467bd"]
    panel_w, panel_h, top, left = 260, 200, 50, 60
    figures = [("mob", "mob per run (inversions + push-aways + s lost)"), ("mission_time_s", "mission time (s)")]
    width = left + len(sets) * (panel_w + 30)
    height = top + len(figures) * (panel_h + 60) + 40
    svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
           f'font-family="sans-serif" font-size="11">',
           f'<rect width="{width}" height="{height}" fill="white"/>',
           f'<text x="{left}" y="20" font-size="14">The mob at corridor mouths: every run, and the median</text>']
    for fi, (key, label) in enumerate(figures):
        y0 = top + fi * (panel_h + 60)
        values = [num(r, key) for n in names for r in data[n] if r["arrived"]]
        hi = max(values) * 1.05 or 1.0
        lo = 0.0 if key == "mob" else min(values) * 0.95
        for si, s in enumerate(sets):
            x0 = left + si * (panel_w + 30)
            svg.append(f'<rect x="{x0}" y="{y0}" width="{panel_w}" height="{panel_h}" fill="none" stroke="#999"/>')
            svg.append(f'<text x="{x0 + 4}" y="{y0 - 6}">{s}: {label}</text>')
            for t in range(5):
                v = lo + (hi - lo) * t / 4
                yy = y0 + panel_h - panel_h * t / 4
                svg.append(f'<text x="{x0 - 4}" y="{yy + 4:.1f}" text-anchor="end" fill="#666">{v:.0f}</text>')
            for ni, n in enumerate(names):
                xc = x0 + panel_w * (ni + 0.5) / len(names)
                vs = [num(r, key) for r in data[n] if r["set"] == s and r["arrived"]]
                for k, v in enumerate(vs):
                    yy = y0 + panel_h - panel_h * (v - lo) / (hi - lo)
                    dx = (k - len(vs) / 2) * 2.0
                    svg.append(f'<circle cx="{xc + dx:.1f}" cy="{yy:.1f}" r="2.5" fill="{colours[ni]}" '
                               f'fill-opacity="0.7"/>')
                m = statistics.median(vs)
                yy = y0 + panel_h - panel_h * (m - lo) / (hi - lo)
                svg.append(f'<line x1="{xc - 18:.1f}" x2="{xc + 18:.1f}" y1="{yy:.1f}" y2="{yy:.1f}" '
                           f'stroke="{colours[ni]}" stroke-width="2.5"/>')
                svg.append(f'<text x="{xc:.1f}" y="{y0 + panel_h + 14}" text-anchor="middle">{n}</text>')
    svg.append(f'<text x="{left}" y="{height - 10}" fill="#666">{len(sets)} sets; '
               f'{", ".join(names)}; one dot per run (seed), bar: median</text>')
    svg.append("</svg>")
    open(path, "w").write("\n".join(svg) + "\n")


if __name__ == "__main__":
    main()
