#!/usr/bin/python3
"""Plots and verdicts of the validation study (issue 10, docs/validation.md) from boxdem HDF5 files.

Usage: /usr/bin/python3 tools/validation/plots.py RESULTS_DIR OUT_DIR [TABLES_DIR]

RESULTS_DIR holds A/<variant>_seed<k>.h5 (pads none/soft/hard) and B/<variant>_seed<k>.h5
(asperity breakage, pads none/soft), as tools/validation/run_campaign.sh downloads them.
Writes OUT_DIR/*.png, TABLES_DIR/numbers.json (every per-run value and every paired comparison) and
TABLES_DIR/verdicts.md (the verdict tables that docs/validation.md quotes); TABLES_DIR defaults to
tools/validation/results.
Needs h5py, numpy and matplotlib (Debian: python3-h5py python3-matplotlib).
"""
import glob
import json
import math
import os
import re
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

COLORS = {"none": "tab:red", "soft": "tab:blue", "hard": "tab:green"}
LABELS = {"none": "no pad", "soft": "soft pad", "hard": "hard pad"}
ORDER = ["none", "soft", "hard"]
# one-sided 95 % quantiles of Student's t (two-sided 90 % CI), by degrees of freedom
T95 = {1: 6.314, 2: 2.920, 3: 2.353, 4: 2.132, 5: 2.015, 6: 1.943, 7: 1.895, 8: 1.860, 9: 1.833,
       10: 1.812, 15: 1.753, 20: 1.725, 30: 1.697}


def t95(df):
    keys = sorted(k for k in T95 if k <= df)
    return T95[keys[-1]] if keys else float("nan")


def text(ds):
    v = ds[()]
    if isinstance(v, bytes):
        v = v.decode()
    if isinstance(v, np.ndarray):
        v = v.tolist()
        if isinstance(v, list) and v and isinstance(v[0], bytes):
            v = v[0].decode()
    return v


def load_run(path):
    r = {"path": path}
    with h5py.File(path, "r") as f:
        ob = f["observables"]
        r["obs"] = {k: ob[k][()] for k in ob.keys() if isinstance(ob[k], h5py.Dataset)}
        cy = f["cycles"]
        r["cycles"] = {k: cy[k][()] for k in cy.keys() if isinstance(cy[k], h5py.Dataset)}
        r["summary"] = json.loads(text(f["summary"]))
        r["breakage"] = None
        if "breakage" in f and isinstance(f["breakage"], h5py.Group):
            g = f["breakage"]
            r["breakage"] = {k: g[k][()] for k in g.keys() if isinstance(g[k], h5py.Dataset)}
        r["snap"] = {}
        for load in ("min_load", "max_load"):
            key = "connectivity/" + load
            if key in f:
                g = f[key]
                r["snap"][load] = {k: g[k][()] for k in g.keys() if isinstance(g[k], h5py.Dataset)}
        r["pad"] = json.loads(text(f["pad"])) if "pad" in f else None
        r["snap_group"], r["snap_force_N"] = None, None
        if "particles/max_load/group" in f:
            r["snap_group"] = f["particles/max_load/group"][()]
            r["snap_force_N"] = float(f["particles/max_load"].attrs.get("sleeper_force_N", np.nan))
    return r


def sleeper_ballast_share(run):
    """The share of the sleeper's load at the last cycle's peak carried by ballast touching the
    sleeper itself (with a pad: stones that came through it). From the summary where the run
    reports it; for results written before it did, from the peak snapshot's contact network: the
    sleeper is the box test's sixth wall (index 5, -6 in body_b) and the ballast is group 1. The
    snapshot has no contact normals, so the crib stones on the sleeper's side faces count too;
    their friction carried at most 0.1 % of the peak in the smoke and paper runs."""
    rows = run["summary"]["cycles"]
    if rows and rows[-1].get("sleeper_ballast_load_fraction") is not None:
        return float(rows[-1]["sleeper_ballast_load_fraction"])
    snap, grp = run["snap"].get("max_load"), run.get("snap_group")
    if snap is None or grp is None or not run.get("snap_force_N"):
        return float("nan")
    a, b, fz = np.asarray(snap["body_a"]), np.asarray(snap["body_b"]), np.asarray(snap["force"])[:, 2]
    on = (b == -6) & (np.asarray(grp)[a] == 1)
    return float(-fz[on].sum() / run["snap_force_N"])


def load_dir(d):
    runs = {}
    for p in sorted(glob.glob(os.path.join(d, "*_seed*.h5"))):
        m = re.match(r"(.+)_seed(\d+)\.h5$", os.path.basename(p))
        runs.setdefault(m.group(1), {})[int(m.group(2))] = load_run(p)
    return runs


def last(run, name):
    """The value at the last cycle of the summary's per-cycle table."""
    rows = run["summary"]["cycles"]
    return float(rows[-1][name]) if rows[-1].get(name) is not None else float("nan")


def per_cycle(run, name):
    return np.array([float(r[name]) if r.get(name) is not None else np.nan
                     for r in run["summary"]["cycles"]])


def valid(run):
    """The servo reached >= 95 % of the target peak in every cycle and the last cycle's resilient
    displacement is > 0 (so its K is defined); otherwise the sleeper was still sinking at the
    servo's speed limit, or still sinking while unloading, and settlement and K describe the
    servo or a bed giving way, not the bed's response. An undefined K in an earlier cycle (the
    first load of a loose bed, as in every smoke run without a pad) does not count against it."""
    target = float(np.max(run["obs"]["target_force"])) / 1e3
    peaks = per_cycle(run, "peak_force_kN")
    res = per_cycle(run, "resilient_displacement_mm")
    return bool(np.all(peaks >= 0.95 * target) and res[-1] > 0)


def paired(runs, a, b, fn, only_valid=False):
    """Paired differences fn(a) - fn(b) over the seeds both variants have (both runs valid if
    only_valid)."""
    seeds = sorted(set(runs.get(a, {})) & set(runs.get(b, {})))
    if only_valid:
        seeds = [s for s in seeds if valid(runs[a][s]) and valid(runs[b][s])]
    # A seed where either run has no value (K undefined: the sleeper did not rise while
    # unloading) drops out of the pair, and is listed.
    undefined = [s for s in seeds if not (np.isfinite(fn(runs[a][s])) and np.isfinite(fn(runs[b][s])))]
    seeds = [s for s in seeds if s not in undefined]
    d = np.array([fn(runs[a][s]) - fn(runs[b][s]) for s in seeds])
    out = {"seeds": seeds, "diffs": d.tolist(), "n": len(d), "seeds_undefined": undefined,
           "a": [fn(runs[a][s]) for s in seeds], "b": [fn(runs[b][s]) for s in seeds]}
    if len(d) >= 1:
        out["mean"] = float(d.mean())
    if len(d) >= 2:
        sd = float(d.std(ddof=1))
        half = t95(len(d) - 1) * sd / math.sqrt(len(d))
        out.update(sd=sd, ci90=[out["mean"] - half, out["mean"] + half])
    return out


def verdict(p, expect):
    """expect = -1 (a < b expected) or +1. Agree if the 90 % CI lies on the expected side."""
    if "ci90" not in p:
        return "inconclusive (n < 2)"
    lo, hi = p["ci90"]
    if expect * lo > 0 and expect * hi > 0:
        return "agree"
    if expect * lo < 0 and expect * hi < 0:
        return "disagree"
    signs = sum(1 for x in p["diffs"] if x * expect > 0)
    return f"inconclusive ({signs}/{p['n']} seeds in the paper's direction)"


def fmt(x, nd=3):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    return f"{x:.{nd}g}" if abs(x) < 1e-2 or abs(x) >= 1e4 else f"{x:.{nd}f}".rstrip("0").rstrip(".")


def save(fig, out, name):
    fig.tight_layout()
    fig.savefig(os.path.join(out, name), dpi=110)
    plt.close(fig)
    print("wrote", os.path.join(out, name))


def seeds_scatter(ax, runs, variants, fn, ylabel, title):
    """Mean +- std bars with every seed as a dot."""
    for i, v in enumerate(variants):
        vals = np.array([fn(runs[v][s]) for s in sorted(runs.get(v, {}))])
        if not len(vals):
            continue
        sd = vals.std(ddof=1) if len(vals) > 1 else 0
        ax.bar(i, vals.mean(), yerr=sd, color=COLORS[v], alpha=0.5, capsize=6)
        ax.plot(np.full(len(vals), i) + np.linspace(-0.15, 0.15, len(vals)), vals, "ko", ms=4)
    ax.set_xticks(range(len(variants)), [LABELS[v] for v in variants])
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)


def per_cycle_plot(ax, runs, variants, name, ylabel, title):
    """Mean +- sd per cycle (variants offset sideways), every seed as a small dot, valid runs
    (see valid()) filled, the others hollow."""
    kmax = 1
    for i, v in enumerate(variants):
        if v not in runs:
            continue
        seeds = sorted(runs[v])
        m = np.array([per_cycle(runs[v][s], name) for s in seeds])
        k = np.arange(1, m.shape[1] + 1) + (i - (len(variants) - 1) / 2) * 0.12
        kmax = max(kmax, m.shape[1])
        for s, row in zip(seeds, m):
            ok = valid(runs[v][s])
            ax.plot(k + 0.04, row, "o", ms=4, color=COLORS[v], mfc=COLORS[v] if ok else "white")
            if len(row) > 1:
                ax.plot(k + 0.04, row, "-", color=COLORS[v], alpha=0.25, lw=0.8)
        sd = m.std(axis=0, ddof=1) if len(m) > 1 else np.zeros(m.shape[1])
        ax.errorbar(k, m.mean(axis=0), yerr=sd, fmt="s-", color=COLORS[v], capsize=5, ms=7,
                    label=f"{LABELS[v]} (n={len(m)})")
    ax.set_xticks(range(1, kmax + 1))
    ax.set_xlim(0.5, kmax + 0.5)
    ax.set_xlabel("cycle   (squares: mean +- sd; dots: seeds; hollow: not valid)", fontsize=8)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)


def main():
    res, out = sys.argv[1], sys.argv[2]
    tables = sys.argv[3] if len(sys.argv) > 3 else os.path.join(os.path.dirname(os.path.abspath(__file__)), "results")
    os.makedirs(out, exist_ok=True)
    os.makedirs(tables, exist_ok=True)
    A = load_dir(os.path.join(res, "A"))
    B = load_dir(os.path.join(res, "B"))
    va = [v for v in ORDER if v in A]
    vb = [v for v in ORDER if v in B]
    numbers = {"runs": {}, "comparisons": {}}
    for camp, runs in (("A", A), ("B", B)):
        for v in runs:
            for s, r in runs[v].items():
                run = r["summary"].get("run", {})
                numbers["runs"][f"{camp}/{v}/seed{s}"] = {
                    "wall_time_s": run.get("wall_time_s"),
                    "cycles": r["summary"]["cycles"],
                    "run": run,
                    "warnings": r["summary"].get("warnings"),
                }

    # Fig. 9: deflection vs time, and the servo: target vs achieved force
    fig, axs = plt.subplots(1, 2, figsize=(12, 4))
    ax = axs[0]
    for v in va:
        for j, s in enumerate(sorted(A[v])):
            o = A[v][s]["obs"]
            ax.plot(o["time"], o["sleeper_displacement"] * 1e3, color=COLORS[v], lw=0.8,
                    alpha=0.7, label=f"{LABELS[v]}" if j == 0 else None)
    ax.set_xlabel("time since cyclic loading began (s)")
    ax.set_ylabel("sleeper deflection (mm)")
    ax.set_title("Fig. 9: sleeper deflection vs time (every seed)", fontsize=10)
    ax.legend(fontsize=8)
    ax = axs[1]
    for v in va:
        for j, s in enumerate(sorted(A[v])):
            o = A[v][s]["obs"]
            if j == 0 and v == va[0]:
                ax.plot(o["time"], o["target_force"] / 1e3, "k--", lw=1.2, label="target")
            ax.plot(o["time"], o["achieved_force"] / 1e3, color=COLORS[v], lw=0.7, alpha=0.7,
                    label=f"achieved, {LABELS[v]}" if j == 0 else None)
    ax.set_xlabel("time since cyclic loading began (s)")
    ax.set_ylabel("force on the sleeper (kN)")
    ax.set_title("servo: target vs achieved force (every seed)", fontsize=10)
    ax.legend(fontsize=8)
    save(fig, out, "fig09_deflection.png")

    # Figs. 10/17 and 11/18: settlement and stiffness per cycle
    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    per_cycle_plot(axs[0], A, va, "permanent_settlement_mm", "permanent settlement (mm)",
                   "Figs. 10/17: permanent settlement per cycle (mean +- sd)")
    per_cycle_plot(axs[1], A, va, "stiffness_kN_per_mm", "trackbed stiffness (kN/mm)",
                   "Figs. 11/18: trackbed stiffness per cycle (mean +- sd)")
    save(fig, out, "fig10_11_17_18_settlement_stiffness.png")

    # Fig. 12: interface particles and contacts at min and max load, last cycle
    fig, axs = plt.subplots(1, 4, figsize=(13, 3.6))
    for ax, name in zip(axs, ["interface_particles_min_load", "interface_particles_max_load",
                              "interface_contacts_min_load", "interface_contacts_max_load"]):
        seeds_scatter(ax, A, va, lambda r, n=name: last(r, n), name.split("_")[1],
                      "Fig. 12: " + name.replace("_", " "))
    save(fig, out, "fig12_interface.png")

    # Figs. 14-15: max and mean contact force vs time and per run
    fig, axs = plt.subplots(2, 2, figsize=(11, 7))
    for v in va:
        for j, s in enumerate(sorted(A[v])):
            o = A[v][s]["obs"]
            lab = LABELS[v] if j == 0 else None
            axs[0, 0].plot(o["time"], o["max_contact_force"] / 1e3, color=COLORS[v], lw=0.7,
                           alpha=0.7, label=lab)
            axs[0, 1].plot(o["time"], o["mean_contact_force"], color=COLORS[v], lw=0.7,
                           alpha=0.7, label=lab)
    axs[0, 0].set_ylabel("max contact force (kN)")
    axs[0, 1].set_ylabel("mean contact force (N)")
    for ax in axs[0]:
        ax.set_xlabel("time (s)")
        ax.legend(fontsize=8)
    axs[0, 0].set_title("Fig. 14: maximum contact force vs time", fontsize=10)
    axs[0, 1].set_title("Fig. 15: mean contact force vs time", fontsize=10)
    seeds_scatter(axs[1, 0], A, va, lambda r: last(r, "max_contact_force_N") / 1e3, "kN",
                  "largest contact force over the last cycle")
    seeds_scatter(axs[1, 1], A, va, lambda r: last(r, "mean_contact_force_N"), "N",
                  "time-averaged mean contact force, last cycle")
    save(fig, out, "fig14_15_contact_forces.png")

    # Fig. 16: side and bottom wall forces at the peak of the last cycle
    fig, axs = plt.subplots(1, 2, figsize=(9, 3.8))
    seeds_scatter(axs[0], A, va, lambda r: last(r, "side_wall_force_kN"), "kN",
                  "Fig. 16: side walls (y = 0 + y = W), peak")
    seeds_scatter(axs[1], A, va, lambda r: last(r, "bottom_wall_force_kN"), "kN",
                  "Fig. 16: bottom minus ballast weight, peak")
    save(fig, out, "fig16_wall_forces.png")

    # Fig. 13: contact force network at max load of the last cycle, seed 1, x-z projection
    common = sorted(set.intersection(*[set(A[v]) for v in va])) if va else []
    ok = [s for s in common if all(valid(A[v][s]) for v in va)]
    s0 = (ok or common or [None])[0]  # the first seed whose runs are all valid
    if s0 is not None:
        fig, axs = plt.subplots(1, len(va), figsize=(4.2 * len(va), 3.6), squeeze=False)
        fmax = 0
        for v in va:
            c = A[v].get(s0, {}).get("snap", {}).get("max_load")
            if c and "force_magnitude" in c and len(c["force_magnitude"]):
                fmax = max(fmax, float(np.max(c["force_magnitude"])))
        for ax, v in zip(axs[0], va):
            c = A[v].get(s0, {}).get("snap", {}).get("max_load")
            if c and "line_points" in c:
                pts, con, fm = c["line_points"], c["line_connectivity"].reshape(-1, 2), c["force_magnitude"]
                for (i0, i1), fval in zip(con, fm):
                    ax.plot([pts[i0, 0], pts[i1, 0]], [pts[i0, 2], pts[i1, 2]], "k-",
                            lw=0.2 + 3.0 * fval / fmax if fmax else 0.5)
            ax.set_aspect("equal")
            ax.set_xlabel("x (m)")
            ax.set_ylabel("z (m)")
            ax.set_title(f"Fig. 13: {LABELS[v]}, seed {s0}, max load (x-z)", fontsize=10)
        save(fig, out, "fig13_force_network.png")

    # Figs. 20-21: breakage
    if vb:
        fig, axs = plt.subplots(1, 3, figsize=(14, 3.8))
        for v in vb:
            for j, s in enumerate(sorted(B[v])):
                br = B[v][s]["breakage"] or {}
                t = np.sort(np.asarray(br.get("time", [])))
                axs[0].step(np.concatenate([[0], t]), np.arange(len(t) + 1), where="post",
                            color=COLORS[v], alpha=0.7, label=LABELS[v] if j == 0 else None)
                pos = np.asarray(br.get("position", np.zeros((0, 3)))).reshape(-1, 3)
                axs[1].plot(pos[:, 0], pos[:, 2], "o", color=COLORS[v], ms=3, alpha=0.6,
                            label=LABELS[v] if j == 0 else None)
        axs[0].set_xlabel("time (s)")
        axs[0].set_ylabel("broken asperities (cumulative)")
        axs[0].set_title("Fig. 20: broken asperities vs time (every seed)", fontsize=10)
        axs[0].legend(fontsize=8)
        axs[1].set_xlabel("x (m)")
        axs[1].set_ylabel("z (m)")
        axs[1].set_title("Fig. 21: where bonds broke (x-z, all seeds)", fontsize=10)
        axs[1].legend(fontsize=8)
        zn = ["sleeper/pad\ninterface", "beneath\nsleeper", "elsewhere"]
        w = 0.8 / len(vb)
        for i, v in enumerate(vb):
            counts = np.array([[np.sum(np.asarray((B[v][s]["breakage"] or {}).get("zone", [])) == z)
                                for z in range(3)] for s in sorted(B[v])], float)
            axs[2].bar(np.arange(3) + i * w, counts.mean(axis=0), w,
                       yerr=counts.std(axis=0, ddof=1) if len(counts) > 1 else None,
                       color=COLORS[v], alpha=0.6, capsize=4, label=f"{LABELS[v]} (n={len(counts)})")
        axs[2].set_xticks(np.arange(3) + w * (len(vb) - 1) / 2, zn)
        axs[2].set_ylabel("broken bonds per run")
        axs[2].set_title("Fig. 21: breaks by zone (mean +- sd)", fontsize=10)
        axs[2].legend(fontsize=8)
        nbreaks = sum(len(np.asarray((B[v][s]["breakage"] or {}).get("zone", []))) for v in vb for s in B[v])
        if nbreaks == 0:
            for ax in axs:
                ax.text(0.5, 0.5, f"no bond broke in any of the\n{sum(len(B[v]) for v in vb)} breakage runs",
                        transform=ax.transAxes, ha="center", va="center", fontsize=11, color="0.3")
        save(fig, out, "fig20_21_breakage.png")

    # Paired comparisons and verdicts
    L = lambda n: (lambda r: last(r, n))  # noqa: E731
    nbr = lambda r: float(len(np.asarray((r["breakage"] or {}).get("zone", []))))  # noqa: E731
    G = lambda r: (last(r, "permanent_settlement_mm") - float(r["summary"]["cycles"][0]["permanent_settlement_mm"])  # noqa: E731
                   if len(r["summary"]["cycles"]) > 1 else float("nan"))
    rows = [
        ("A pad reduces permanent settlement (soft)", A, "soft", "none", L("permanent_settlement_mm"), -1, "mm"),
        ("A pad reduces permanent settlement (hard)", A, "hard", "none", L("permanent_settlement_mm"), -1, "mm"),
        # "more as cycles go on": what the run settled after its first cycle
        ("A pad reduces settlement more as cycles go on (soft): settlement after cycle 1", A, "soft", "none", G, -1, "mm"),
        ("A pad reduces settlement more as cycles go on (hard): settlement after cycle 1", A, "hard", "none", G, -1, "mm"),
        ("A pad lowers trackbed stiffness (soft)", A, "soft", "none", L("stiffness_kN_per_mm"), -1, "kN/mm"),
        ("A pad lowers trackbed stiffness (hard)", A, "hard", "none", L("stiffness_kN_per_mm"), -1, "kN/mm"),
        ("Softer pad: less settlement than hard", A, "soft", "hard", L("permanent_settlement_mm"), -1, "mm"),
        ("Softer pad: lower stiffness than hard", A, "soft", "hard", L("stiffness_kN_per_mm"), -1, "kN/mm"),
        ("More particles touch sleeper/pad, max load (soft)", A, "soft", "none", L("interface_particles_max_load"), +1, "particles"),
        ("More particles touch sleeper/pad, min load (soft)", A, "soft", "none", L("interface_particles_min_load"), +1, "particles"),
        ("More interface contacts, max load (soft)", A, "soft", "none", L("interface_contacts_max_load"), +1, "contacts"),
        ("Pad lowers max contact force (soft)", A, "soft", "none", L("max_contact_force_N"), -1, "N"),
        ("Pad raises mean contact force (soft)", A, "soft", "none", L("mean_contact_force_N"), +1, "N"),
        ("Side walls carry more with a pad (soft)", A, "soft", "none", L("side_wall_force_kN"), +1, "kN"),
        ("Bottom carries less with a pad (soft)", A, "soft", "none", L("bottom_wall_force_kN"), -1, "kN"),
        ("Pad reduces broken asperities (breakage runs)", B, "soft", "none", nbr, -1, "bonds"),
        ("Breakage runs: pad reduces settlement", B, "soft", "none", L("permanent_settlement_mm"), -1, "mm"),
    ]
    md = ["| finding | paired difference | unit | all seeds: n | mean | sd | 90 % CI | verdict | valid pairs only: n | mean | 90 % CI | verdict |",
          "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for title, runs, a, b, fn, expect, unit in rows:
        if a not in runs or b not in runs:
            continue
        p = paired(runs, a, b, fn)
        p["verdict"] = verdict(p, expect)
        p["expected_sign"] = expect
        q = paired(runs, a, b, fn, only_valid=True)
        q["verdict"] = verdict(q, expect)
        p["valid_pairs_only"] = q
        numbers["comparisons"][title] = p
        ci = f"[{fmt(p['ci90'][0])}, {fmt(p['ci90'][1])}]" if "ci90" in p else "n/a"
        cq = f"[{fmt(q['ci90'][0])}, {fmt(q['ci90'][1])}]" if "ci90" in q else "n/a"
        md.append(f"| {title} | {a} − {b} | {unit} | {p['n']} | {fmt(p.get('mean'))} | "
                  f"{fmt(p.get('sd'))} | {ci} | {p['verdict']} | {q['n']} (seeds {','.join(map(str, q['seeds']))}) | "
                  f"{fmt(q.get('mean'))} | {cq} | {q['verdict']} |")

    # Where breaks gather: share of breaks in zones 0 (interface) and 1 (beneath the sleeper)
    where = {}
    for v in vb:
        shares = []
        for s in sorted(B[v]):
            z = np.asarray((B[v][s]["breakage"] or {}).get("zone", []))
            if len(z):
                shares.append(float(np.mean((z == 0) | (z == 1))))
        where[v] = {"share_zone01_per_seed": shares,
                    "zone_counts_per_seed": {str(s): [int(np.sum(np.asarray((B[v][s]["breakage"] or {}).get("zone", [])) == k)) for k in range(3)]
                                             for s in sorted(B[v])}}
        if shares:
            where[v]["mean"] = float(np.mean(shares))
            if len(shares) > 1:
                sd = float(np.std(shares, ddof=1))
                h = t95(len(shares) - 1) * sd / math.sqrt(len(shares))
                where[v].update(sd=sd, ci90=[where[v]["mean"] - h, where[v]["mean"] + h])
    numbers["breakage_where"] = where
    for v, w in where.items():
        if "mean" in w:
            ci = f"[{fmt(w['ci90'][0])}, {fmt(w['ci90'][1])}]" if "ci90" in w else "n/a"
            md.append(f"| Breaks gather at the interface / beneath the sleeper ({LABELS[v]}) | "
                      f"share of breaks in zones 0+1 | 1 | {len(w['share_zone01_per_seed'])} | "
                      f"{fmt(w['mean'])} | {fmt(w.get('sd'))} | {ci} | see text | | | | |")

    # magnitudes, and how well the servo followed the load
    mag = {}
    for camp, runs in (("A", A), ("B", B)):
        for v in runs:
            rs = [runs[v][s] for s in sorted(runs[v])]
            st = [last(r, "permanent_settlement_mm") for r in rs]
            k = [last(r, "stiffness_kN_per_mm") for r in rs]
            wt = [r["summary"].get("run", {}).get("wall_time_s") for r in rs]
            peak = [max(per_cycle(r, "peak_force_kN")) for r in rs]
            target = [float(np.max(r["obs"]["target_force"])) / 1e3 for r in rs]
            nvalid = sum(1 for r in rs if valid(r))
            undefined = sum(1 for r in rs if np.any(per_cycle(r, "resilient_displacement_mm") <= 0)
                            or np.any(np.isnan(per_cycle(r, "stiffness_kN_per_mm"))))
            kd = [x for x in k if np.isfinite(x)]  # runs whose last K is defined
            mag[f"{camp}/{v}"] = {"settlement_mm_mean": float(np.mean(st)),
                                  "settlement_mm_sd": float(np.std(st, ddof=1)) if len(st) > 1 else None,
                                  "stiffness_kN_per_mm_mean": float(np.mean(kd)) if kd else None,
                                  "stiffness_kN_per_mm_sd": float(np.std(kd, ddof=1)) if len(kd) > 1 else None,
                                  "stiffness_defined_runs": len(kd),
                                  "peak_over_target": [p / t for p, t in zip(peak, target)],
                                  "stiffness_undefined_runs": undefined, "valid_runs": nvalid,
                                  # Results written before d02a829 set this flag from any pad contact
                                  # (stones and sleeper face included); later ones from the lattice's
                                  # own overlap (pad_peak_lattice_overlap_ratio > 0.5).
                                  "pad_lattice_collapsed": [r["summary"].get("run", {}).get("pad_lattice_collapsed") for r in rs],
                                  "sleeper_ballast_share": [sleeper_ballast_share(r) for r in rs],
                                  "wall_time_s": wt, "n": len(st)}
    numbers["magnitudes"] = mag
    md.append("")
    md.append("| campaign/pad | n | settlement after last cycle (mm) | stiffness (kN/mm) | runs with resilient displacement <= 0 in some cycle | achieved peak / target peak | valid runs | pad lattice collapsed | share of the last peak load on stones touching the sleeper | wall time per run (s) |")
    md.append("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for key, m in mag.items():
        wt = ", ".join(f"{x:.0f}" for x in m["wall_time_s"] if x is not None)
        pr = ", ".join(f"{x:.2f}" for x in m["peak_over_target"])
        md.append(f"| {key} | {m['n']} | {fmt(m['settlement_mm_mean'])} ± {fmt(m['settlement_mm_sd'])} | "
                  f"{fmt(m['stiffness_kN_per_mm_mean'])} ± {fmt(m['stiffness_kN_per_mm_sd'])} (n={m['stiffness_defined_runs']}) | "
                  f"{m['stiffness_undefined_runs']} | {pr} | {m['valid_runs']} | "
                  f"{sum(1 for x in m['pad_lattice_collapsed'] if x)} of {m['n']} | "
                  f"{', '.join(f'{x:.2f}' for x in m['sleeper_ballast_share'])} | {wt} |")
    with open(os.path.join(tables, "numbers.json"), "w") as f:
        json.dump(numbers, f, indent=1, default=lambda x: x.tolist() if hasattr(x, "tolist") else str(x))
    with open(os.path.join(tables, "verdicts.md"), "w") as f:
        f.write("\n".join(md) + "\n")
    print("\n".join(md))


if __name__ == "__main__":
    main()
