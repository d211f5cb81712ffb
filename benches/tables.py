#!/usr/bin/env python3
"""Markdown tables for docs/benchmarks.md from `wasn bench tasks --out DIR`.

    python3 benches/tables.py docs/benchmarks/results.csv [results.json]

Prints the household headline table, the 40-room grid table at p_move 0.3,
p_fp 0.2, and (with results.json) the last-50 learning figures.
"""
import csv
import json
import sys


def f(x, n=2):
    return f"{float(x):.{n}f}"


def main():
    rows = list(csv.DictReader(open(sys.argv[1])))
    house = [r for r in rows if r["world"] == "household"]
    print("| agent | success | 95 % CI | cost | cost / oracle | moved | not moved "
          "| wrong decl. / ep. | infeasible / ep. | pointless / ep. | decision p50 / p99 ms |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in house:
        lat = "–" if float(r["latency_p50_ms"]) == 0 else f"{f(r['latency_p50_ms'])} / {f(r['latency_p99_ms'], 1)}"
        name = f"**{r['agent']}**" if r["agent"] in ("dummy", "learning") else r["agent"]
        print(f"| {name} | {f(r['success'])} | [{f(r['success_low'])}, {f(r['success_high'])}] "
              f"| {f(r['cost'], 1)} | {f(r['cost_ratio'])} | {f(r['cost_ratio_moved'])} "
              f"| {f(r['cost_ratio_still'])} | {f(r['wrong_declarations'], 3)} | {f(r['infeasible'])} "
              f"| {f(r['pointless'])} | {lat} |")
    print()
    for rooms in ("8", "40"):
        grid = [r for r in rows if r["world"] != "household" and r["rooms"] == rooms
                and r["p_move"] in ("0.3", "0.30") and r["p_fp"] in ("0.2", "0.20")]
        if not grid:
            continue
        print(f"{rooms} rooms, p_move 0.3, p_fp 0.2:\n")
        print("| p_confuse | agent | success | cost / oracle | moved | not moved | wrong decl. | infeasible | pointless |")
        print("|---|---|---|---|---|---|---|---|---|")
        for r in grid:
            if r["agent"] in ("static", "exhaustive-sweep", "oracle", "paper-learning"):
                continue
            print(f"| {r['p_confuse']} | {r['agent']} | {f(r['success'])} | {f(r['cost_ratio'])} "
                  f"| {f(r['cost_ratio_moved'])} | {f(r['cost_ratio_still'])} "
                  f"| {f(r['wrong_declarations'], 3)} | {f(r['infeasible'])} | {f(r['pointless'])} |")
        print()
    if len(sys.argv) > 2:
        d = json.load(open(sys.argv[2]))
        print("| agent | last-50 cost | last-50 success |")
        print("|---|---|---|")
        for r in d["results"]:
            if r["cell"].get("household") and r.get("cost_curve"):
                cc, s = r["cost_curve"][-50:], r["curve"][-50:]
                print(f"| {r['agent']} | {sum(cc) / len(cc):.2f} | {sum(s) / len(s):.2f} |")


if __name__ == "__main__":
    main()
