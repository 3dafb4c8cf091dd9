#!/usr/bin/env python3
"""The issue 30 box-study table from `boxdem run` summaries (stdout JSON).

usage: table.py NONE.sum.json SOFT.sum.json HARD.sum.json [SEED]

Prints one markdown row per run: settlement after cycles 1 and 3, K per cycle, the series
estimate 1/(1/K_none + 1/(C_sec A)) with the no-pad run's cycle-2 K (C_sec: the 0.04-0.53 MPa
secant, 0.227 soft / 0.425 hard N/mm^3; A = 0.0152 m^2, the smoke sleeper's base), the share of
the peak load on stones touching the sleeper and its rim part, the largest pad overlaps, and the
steps with the smallest step. Then the acceptance checks of the issue for the seed.
"""
import json
import sys

C_SEC = {"soft": 0.227, "hard": 0.425}  # N/mm^3
AREA_MM2 = 0.0152e6


def load(path):
    with open(path) as f:
        return json.load(f)


def ks(s):
    return [c.get("stiffness_kN_per_mm") for c in s["cycles"]]


def fmt_k(v):
    return "undefined" if v is None else f"{v:.2f}"


def main():
    none, soft, hard = (load(p) for p in sys.argv[1:4])
    seed = sys.argv[4] if len(sys.argv) > 4 else "?"
    k_none = ks(none)[1] if len(ks(none)) > 1 else None
    rows, k_last = [], {}
    for name, s in (("none", none), ("soft", soft), ("hard", hard)):
        c = s["cycles"]
        settle = f"{c[0]['permanent_settlement_mm']:.2f} / {c[-1]['permanent_settlement_mm']:.2f} mm"
        k = ks(s)
        k_last[name] = k[-1]
        est = ""
        if name in C_SEC and k_none:
            e = 1.0 / (1.0 / k_none + 1.0 / (C_SEC[name] * AREA_MM2 * 1e-3))
            dev = (k[-1] - e) / e * 100 if k[-1] is not None else float("nan")
            est = f"{e:.2f} ({dev:+.0f} %)"
        share = [x.get("sleeper_ballast_load_fraction", 0.0) for x in c]
        rim = [x.get("sleeper_rim_load_fraction", 0.0) for x in c]
        on = f"{min(share):.3f}-{max(share):.3f}" if name != "none" else f"{max(share):.2f}"
        if name != "none" and max(share) > 0:
            on += f" (rim {min(rim):.3f}-{max(rim):.3f})"
        run = s["run"]
        ov = ""
        if name != "none":
            ov = f"{run.get('pad_peak_lattice_overlap_ratio', 0):.2f} r / {max(x.get('pad_sleeper_overlap_ratio', 0) for x in c):.2f} r"
        steps = f"{run.get('steps', 0):,} ({run.get('timestep_min_s', 0):.1e} s)"
        rows.append(f"| {seed} | {name} | {settle} | {', '.join(fmt_k(v) for v in k)} | {est} | {on} | {ov} | {steps} |")
    print("\n".join(rows))
    bypass_ok = all(max(x.get("sleeper_ballast_load_fraction", 0.0) for x in s["cycles"]) < 0.05
                    for s in (soft, hard))
    order_ok = None not in k_last.values() and k_last["none"] > k_last["hard"] > k_last["soft"]
    print(f"\nseed {seed}: bypass < 0.05 at every peak: {'yes' if bypass_ok else 'no'}; "
          f"K none > hard > soft (last cycle): {'yes' if order_ok else 'no'}")


if __name__ == "__main__":
    main()
