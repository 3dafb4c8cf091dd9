#!/usr/bin/python3
"""Figs. 20-21 of one breakage run (issue 7/10): broken asperities per cycle and where they broke.

Usage: /usr/bin/python3 tools/validation/breakage_run.py RESULT.h5 OUT_DIR [NAME]

Writes OUT_DIR/NAME.png (default name: the file's stem) and OUT_DIR/NAME.json, and prints a
markdown summary. The paper's Fig. 21 finding is that breaks gather at the sleeper interface and
beneath it. A count of breaks by zone says little on its own: the zones hold different numbers of
asperities. So the script also counts every asperity by zone, on the last cycle's max-load
snapshot, and tests the breaks' share in zones 0+1 against that population share (an exact
one-sided binomial test; one run, so this is counting noise only, not seed-to-seed spread).

The zones are the solver's (BoxTest::zone_of): with the band |y - sleeper| within one stone
(0.04 m, scaled with the sleeper's width), zone 0 is the band from one stone below the sleeper
(or pad) bottom upwards, zone 1 the band deeper down, zone 2 the rest. The solver classifies a
break where it happens; for the population the sleeper (or pad) bottom is the snapshot's
`sleeper_bottom_z_m`, or for older files an estimate (estimated_sleeper_bottom).
Needs h5py, numpy and matplotlib (Debian: python3-h5py python3-matplotlib).
"""
import json
import math
import os
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ZONES = ["sleeper/pad interface", "beneath the sleeper", "elsewhere"]
COLORS = ["tab:red", "tab:orange", "k"]


def binom_sf(k, n, p):
    """P(X >= k) for X ~ Binomial(n, p)."""
    return sum(math.comb(n, i) * p**i * (1 - p) ** (n - i) for i in range(k, n + 1))


def clopper_pearson(k, n, level=0.90):
    """Exact two-sided interval for a binomial share (bisection on the tail sums)."""
    a = (1 - level) / 2

    def solve(f):
        lo, hi = 0.0, 1.0
        for _ in range(100):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if f(mid) else (lo, mid)
        return 0.5 * (lo + hi)

    lower = 0.0 if k == 0 else solve(lambda p: binom_sf(k, n, p) < a)
    upper = 1.0 if k == n else solve(lambda p: 1 - binom_sf(k + 1, n, p) > a)
    return lower, upper


def zones_of(pos, box, sleeper_bottom):
    stone = 0.04 * box["sleeper_y_m"] / 0.25
    y0 = 0.5 * (box["width_y_m"] - box["sleeper_y_m"]) - stone
    y1 = 0.5 * (box["width_y_m"] + box["sleeper_y_m"]) + stone
    under = (pos[:, 1] >= y0) & (pos[:, 1] <= y1)
    z = np.full(len(pos), 2)
    z[under & (pos[:, 2] < sleeper_bottom)] = 1
    z[under & (pos[:, 2] >= sleeper_bottom - stone)] = 0
    return z


def estimated_sleeper_bottom(snap, box, ballast, body, ppos, prad):
    """For files written before the snapshots recorded it: with a pad, its lowest sphere's
    bottom; without, the floor of the tallest empty band in the sleeper's footprint (the
    sleeper), which is the top of the highest stone beneath it. Stones that rolled onto a
    sleeper sunk below the shoulders lie above that band, so the highest stone top overall is
    not the answer."""
    pad = snap["group"][()][body] == 2
    if np.any(pad):
        return float(np.min(ppos[pad, 2] - prad[pad]))
    x_lo = 0.5 * (box["length_x_m"] - box["sleeper_x_m"])
    y_lo = 0.5 * (box["width_y_m"] - box["sleeper_y_m"])
    foot = ballast[body] & (ppos[:, 0] >= x_lo) & (ppos[:, 0] <= x_lo + box["sleeper_x_m"])
    foot &= (ppos[:, 1] >= y_lo) & (ppos[:, 1] <= y_lo + box["sleeper_y_m"])
    lo = ppos[foot, 2] - prad[foot]
    hi = ppos[foot, 2] + prad[foot]
    order = np.argsort(lo)
    # Gaps between stones inside the bed are smaller than a stone; the sleeper's is its height.
    reach, best, floor = -np.inf, 0.5 * box["sleeper_z_m"], float(np.max(hi))
    for i in order:
        if reach > -np.inf and lo[i] - reach > best:
            best, floor = lo[i] - reach, reach
        reach = max(reach, hi[i])
    return float(floor)


def pos_of_breaks(br):
    return np.asarray(br.get("position", np.zeros((0, 3)))).reshape(-1, 3)


def main():
    path, out = sys.argv[1], sys.argv[2]
    name = sys.argv[3] if len(sys.argv) > 3 else os.path.splitext(os.path.basename(path))[0]
    os.makedirs(out, exist_ok=True)
    f = h5py.File(path, "r")
    spec = json.loads(f["parameters/resolved_spec"][()])
    summary = json.loads(f["summary"][()])
    box = spec["bed"]["preparation"]["box"]
    br = {k: f["breakage"][k][()] for k in f["breakage"].keys()}
    cyc = {k: f["cycles"][k][()] for k in f["cycles"].keys()}

    # Asperities on the last cycle's max-load snapshot: ballast bodies of one pebble (a parent
    # clump has two; the pad and the sleeper are not ballast).
    snap = f["particles/max_load"]
    body = snap["pebble_body"][()]
    ppos = snap["pebble_position"][()]
    prad = snap["pebble_radius"][()]
    bpos = snap["position"][()]
    ballast = snap["group"][()] == 1  # kBallastGroup; the pad is group 2
    pebbles_per_body = np.bincount(body, minlength=len(bpos))
    asperity = (pebbles_per_body == 1) & ballast
    y_lo = 0.5 * (box["width_y_m"] - box["sleeper_y_m"])
    if "sleeper_bottom_z_m" in snap.attrs:
        sleeper_bottom = float(snap.attrs["sleeper_bottom_z_m"])
        bottom_from = "solver"
    else:
        sleeper_bottom = estimated_sleeper_bottom(snap, box, ballast, body, ppos, prad)
        bottom_from = "estimated"
    # Where it was when loading began (the displacement is positive downwards).
    obs_t, obs_d = f["observables/time"][()], f["observables/sleeper_displacement"][()]
    start_bottom = sleeper_bottom + float(np.interp(snap.attrs["time"], obs_t, obs_d))
    pop_zone = zones_of(bpos[asperity], box, sleeper_bottom)
    pop = np.array([np.sum(pop_zone == k) for k in range(3)])

    zone = np.asarray(br.get("zone", []), int)
    n = len(zone)
    counts = np.array([np.sum(zone == k) for k in range(3)])
    p01 = float((pop[0] + pop[1]) / pop.sum())
    k01 = int(counts[0] + counts[1])
    res = {
        "file": os.path.basename(path),
        "code_version": summary["run"].get("code_version"),
        "cycles": int(summary["run"]["cycles"]),
        "asperity_mass_scale": summary["run"].get("asperity_mass_scale"),
        "pad": summary["run"].get("pad"),
        "broken_total": n,
        "asperities": int(pop.sum()),
        # The summary's broken_bonds is already cumulative at each cycle's end (docs/results.md).
        "broken_per_cycle": [int(v) for v in np.diff(cyc["broken_bonds"], prepend=0)],
        "cumulative_by_cycle": [int(v) for v in cyc["broken_bonds"]],
        "max_bond_utilisation": [float(v) for v in cyc["max_bond_utilisation"]],
        "bonds_over_half_strength": [int(v) for v in cyc["bonds_over_half_strength"]],
        "permanent_settlement_mm": [float(v) * 1e3 for v in cyc["permanent_settlement"]],
        "stiffness_kN_per_mm": [float(v) * 1e-6 for v in cyc["stiffness"]],
        "break_zone_counts": [int(v) for v in counts],
        "asperity_zone_counts": [int(v) for v in pop],
        "snapshot_sleeper_bottom_z_m": sleeper_bottom,
        "snapshot_sleeper_bottom_from": bottom_from,
        "start_sleeper_bottom_z_m": start_bottom,
        "modes": {str(m): int(np.sum(br["mode"] == m)) for m in np.unique(br.get("mode", []))},
        "wall_time_s": summary["run"].get("wall_time_s"),
        "steps": summary["run"].get("steps"),
    }
    if n:
        lo, hi = clopper_pearson(k01, n)
        res["zones01"] = {"breaks": k01, "share": k01 / n, "ci90": [lo, hi],
                          "population_share": p01, "enrichment": (k01 / n) / p01,
                          "p_one_sided": binom_sf(k01, n, p01)}
        res["per_zone_enrichment"] = [float((counts[k] / n) / (pop[k] / pop.sum())) if pop[k] else None
                                      for k in range(3)]
    # Force chains: does a stone that lost an asperity carry more than its neighbours do? Its
    # largest contact force on the max-load snapshot, as a percentile among every parent clump
    # (uniform on [0, 1] if breaks ignored the force network). The snapshot is the last cycle's,
    # most breaks came earlier, and a stone's chain can move, so this can only dilute a link.
    parent = (pebbles_per_body == 2) & ballast
    con = f["connectivity/max_load"]
    ca, cb, cf = con["body_a"][()], con["body_b"][()], con["force_magnitude"][()]
    fmax = np.zeros(len(bpos))
    np.maximum.at(fmax, ca, cf)
    np.maximum.at(fmax, cb[cb >= 0], cf[cb >= 0])
    # Stones beneath the sleeper carry more than the rest, and breaks gather there, so the rank
    # is also taken among the stones of the break's own zone (the zone test is above).
    parent_pebbles = np.flatnonzero(parent[body])
    parent_zone = np.full(len(bpos), -1)
    parent_zone[parent] = zones_of(bpos[parent], box, sleeper_bottom)
    ranks = np.sort(fmax[parent])
    ranks_in = [np.sort(fmax[parent & (parent_zone == k)]) for k in range(3)]
    pct, pct_in = [], []
    for q in pos_of_breaks(br):
        gap = np.linalg.norm(ppos[parent_pebbles] - q, axis=1) - prad[parent_pebbles]
        b = body[parent_pebbles[np.argmin(gap)]]
        pct.append(float(np.searchsorted(ranks, fmax[b], side="right") / len(ranks)))
        r = ranks_in[parent_zone[b]]
        pct_in.append(float(np.searchsorted(r, fmax[b], side="right") / len(r)))

    def uniform_test(v):
        m = float(np.mean(v))
        zstat = (m - 0.5) / math.sqrt(1.0 / 12.0 / len(v))
        return {"percentiles": v, "mean_percentile": m, "z": zstat,
                "p_one_sided": 0.5 * math.erfc(zstat / math.sqrt(2))}

    if pct:
        res["force_chain"] = {"snapshot_time_s": float(con.attrs["time"]),
                              "among_all_stones": uniform_test(pct),
                              "within_own_zone": uniform_test(pct_in)}
    with open(os.path.join(out, name + ".json"), "w") as fh:
        json.dump(res, fh, indent=1)

    fig, axs = plt.subplots(1, 3, figsize=(15, 4.2))
    t = np.sort(np.asarray(br.get("time", [])))
    axs[0].step(np.concatenate([[0], t]), np.arange(n + 1), where="post", color="k")
    t_end = np.asarray(cyc["t_end"])
    axs[0].plot(t_end, res["cumulative_by_cycle"], "o", color="tab:red", ms=4, label="end of cycle")
    axs[0].set_xlabel("time (s)")
    axs[0].set_ylabel("broken asperities (cumulative)")
    axs[0].set_title(f"Fig. 20: {n} of {pop.sum()} asperities broke in {res['cycles']} cycles", fontsize=10)
    axs[0].legend(fontsize=8)
    pa = bpos[asperity]
    axs[1].plot(pa[:, 1], pa[:, 2], ".", color="0.85", ms=1.5, label="every asperity (snapshot)")
    pos = pos_of_breaks(br)
    for k in range(3):
        m = zone == k
        axs[1].plot(pos[m, 1], pos[m, 2], "o", color=COLORS[k], ms=4, label=f"{ZONES[k]} ({counts[k]})")
    axs[1].add_patch(plt.Rectangle((y_lo, sleeper_bottom), box["sleeper_y_m"], box["sleeper_z_m"],
                                   fill=False, color="tab:blue", lw=1.5))
    # The breaks are where they happened, mostly before the snapshot, while the sleeper was
    # higher: its outline at the start of loading too.
    axs[1].add_patch(plt.Rectangle((y_lo, start_bottom), box["sleeper_y_m"], box["sleeper_z_m"],
                                   fill=False, color="tab:blue", lw=1.0, ls="--"))
    axs[1].set_xlim(0, box["width_y_m"])
    axs[1].set_ylim(0, box["height_z_m"])
    axs[1].set_aspect("equal")
    axs[1].set_xlabel("y (m)")
    axs[1].set_ylabel("z (m)")
    axs[1].set_title("Fig. 21: where asperities broke (y-z; sleeper at the snapshot,\n"
                     "dashed at the start of loading)", fontsize=10)
    axs[1].legend(fontsize=7, loc="lower left")
    w = 0.38
    axs[2].bar(np.arange(3) - w / 2, counts / max(n, 1), w, color=COLORS, label="share of breaks")
    axs[2].bar(np.arange(3) + w / 2, pop / pop.sum(), w, color="0.7", label="share of asperities")
    axs[2].set_xticks(np.arange(3), [z.replace(" the ", "\nthe ").replace("/pad ", "/pad\n") for z in ZONES])
    axs[2].set_ylabel("share")
    axs[2].set_title("breaks against where the asperities are", fontsize=10)
    axs[2].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, name + ".png"), dpi=110)

    print(f"| cycle | {' | '.join(str(i + 1) for i in range(res['cycles']))} |")
    print(f"| --- |{' --- |' * res['cycles']}")
    print(f"| broken (cumulative) | {' | '.join(map(str, res['cumulative_by_cycle']))} |")
    print(f"| settlement (mm) | {' | '.join(f'{v:.1f}' for v in res['permanent_settlement_mm'])} |")
    print(f"| stiffness (kN/mm) | {' | '.join(f'{v:.0f}' if v > 0 else '-' for v in res['stiffness_kN_per_mm'])} |")
    print(f"| max utilisation | {' | '.join(f'{v:.2f}' for v in res['max_bond_utilisation'])} |")
    print()
    print(f"breaks by zone {counts.tolist()} of {n}; asperities by zone {pop.tolist()} of {pop.sum()}")
    if n:
        z = res["zones01"]
        print(f"zones 0+1: {k01}/{n} = {z['share']:.3f} (90 % CI {z['ci90'][0]:.3f}-{z['ci90'][1]:.3f}) "
              f"against {p01:.3f} of the asperities: enrichment {z['enrichment']:.2f}, "
              f"one-sided p = {z['p_one_sided']:.2g}")
    if "force_chain" in res:
        c = res["force_chain"]
        for key, what in (("among_all_stones", "every stone"), ("within_own_zone", "the stones of its zone")):
            u = c[key]
            print(f"force chains: a stone that lost an asperity ranks at percentile {u['mean_percentile']:.2f} "
                  f"(mean of {len(u['percentiles'])}) of {what} by largest contact force at "
                  f"t = {c['snapshot_time_s']:.3f} s; z = {u['z']:.2f}, one-sided p = {u['p_one_sided']:.2g}")


if __name__ == "__main__":
    main()
