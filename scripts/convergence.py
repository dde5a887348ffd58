"""Convergence study dLAC -> LAC: writes docs/convergence.md (tables) and docs/convergence.png.

    python scripts/convergence.py [--out docs] [--quick]
    python scripts/convergence.py --criteria [--out docs]    only the section "By criterion"

--criteria rewrites only that section of docs/convergence.md (between its markers, appended
where absent): the distance of each criterion's chosen member to the continuous LAC
(pyclothoids at alpha = -1, explorer.theory's smooth LAC at alpha = -2/3), N = 12..768.

The plot needs matplotlib (a documentation-only dependency, not needed by the package).
"""
from __future__ import annotations

import argparse
import math
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np

from explorer.io.atomic import write_bytes_atomic
from explorer.analysis.convergence import CRITERIA, c_study, criteria_study, monotone, s_study
from explorer.theory.limits import fit_rate

ALPHAS = (-2.0, -1.0, -0.5, 0.5, 2.0)
C_DATA = (50.0, -40.0)
S_DATA = (40.0, 20.0)
C_NS = (10, 20, 40, 80, 160, 320, 640)
S_NS = (20, 28, 40, 57, 80, 113, 160, 226, 320, 453, 640)   # not only doublings: see docs
FIT_FROM = 40          # rates: least-squares slope over N >= FIT_FROM


def fmt(x, spec=".2e"):
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def rate(rows, key):
    pts = [(r["N"], r[key]) for r in rows if r["N"] >= FIT_FROM and key in r and r[key] > 0]
    return fit_rate(*zip(*pts)) if len(pts) >= 2 else None


def c_section(results) -> list[str]:
    N = results[ALPHAS[0]][-1]["N"]
    out = [f"### C-shaped: theta0 = {C_DATA[0]:g} deg, theta1 = {C_DATA[1]:g} deg, chord (0,0)-(1,0)", "",
           f"Rates are least-squares slopes of log(error) against log N over N >= {FIT_FROM}; "
           f"errors at N = {N}.", "",
           "| alpha | rate H | rate H_shift | rate b | rate length | H | H_shift | b error |",
           "|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for a in ALPHAS:
        rows = results[a]
        last = rows[-1]
        out.append(f"| {a:g} | {fmt(rate(rows, 'H'), '.3f')} | {fmt(rate(rows, 'H_shift'), '.3f')} | "
                   f"{fmt(rate(rows, 'b'), '.3f')} | {fmt(rate(rows, 'length'), '.3f')} | "
                   f"{fmt(last['H'])} | {fmt(last['H_shift'])} | {fmt(last['b'])} |")
    return out + [""]


def s_section(results) -> list[str]:
    out = [f"### S-shaped: theta0 = {S_DATA[0]:g} deg, theta1 = {S_DATA[1]:g} deg", "",
           f"Errors at N = {S_NS[-1]}; H/turn: median of H(limit) / |n kappa - psi_L| over N >= {FIT_FROM} "
           "(the limit member's error follows the quantisation of its turning n kappa before the "
           "inflection edge, |n kappa - psi_L| <= ~1/N).", "",
           "| alpha | rate H(limit) | H/turn | rate H(min-energy, biarc) | limit = min-energy for N |"
           " H(limit) | H(min-energy, LAC) | H(min-energy, biarc) |",
           "|---:|---:|---:|---:|---|---:|---:|---:|"]
    for a in ALPHAS:
        rows = results[a]
        last = rows[-1]
        same = [str(r["N"]) for r in rows if r.get("limit_member") == r["energy_member"]]
        has = "H_limit" in last
        ratio = (statistics.median(r["H_limit"] / abs(r["turn_error"]) for r in rows
                                   if r["N"] >= FIT_FROM and r["turn_error"] != 0) if has else None)
        out.append(f"| {a:g} | {fmt(rate(rows, 'H_limit'), '.3f') if has else 'no LAC'} | {fmt(ratio, '.3f')} | "
                   f"{fmt(rate(rows, 'H_energy_biarc'), '.3f')} | "
                   f"{', '.join(same) if has and same else ('none' if has else '—')} | "
                   f"{fmt(last.get('H_limit'))} | {fmt(last.get('H_energy'))} | {fmt(last['H_energy_biarc'])} |")
    out += ["", "Per N (limit member: n, delta, energy rank among feasible members, 0 = least; "
            "min-energy member: n, delta):", ""]
    for a in ALPHAS:
        out.append(f"alpha = {a:g}:")
        out.append("")
        out.append("| N | members | limit n | limit delta | n kappa - psi_L | rank | H(limit) | min-E n | min-E delta | H(min-E, biarc) |")
        out.append("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for r in results[a]:
            out.append(f"| {r['N']} | {r['members']} | {r.get('limit_n', '—')} | {fmt(r.get('limit_delta'), '.3g')} | "
                       f"{fmt(r.get('turn_error'), '+.2e')} | {r.get('energy_rank_of_limit', '—')} | {fmt(r.get('H_limit'))} | "
                       f"{r['energy_n']} | {fmt(r['energy_delta'], '.3g')} | {fmt(r['H_energy_biarc'])} |")
        out.append("")
    return out


CRIT_NS = (12, 24, 48, 96, 192, 384, 768)
CRIT_ALPHAS = (-1.0, -2 / 3)
BEGIN, END = "<!-- criteria: begin (scripts/convergence.py --criteria) -->", "<!-- criteria: end -->"


def criteria_section() -> list[str]:
    out = [BEGIN, "", "## By criterion: distance to the continuous LAC (issue 26, item 3)", "",
           f"Hausdorff distance (chord 1) of the chosen member to the continuous LAC of the same data, "
           f"N = {', '.join(map(str, CRIT_NS))}; `*`: the chosen member is the two-sided S-dLAC "
           "(docs/two_sided_s.md).  Rate: least-squares slope of log H against log N over N >= "
           f"{FIT_FROM}; monotone: H falls at every doubling.", ""]
    for a in CRIT_ALPHAS:
        for shape, data in (("C", C_DATA), ("S", S_DATA)):
            res = criteria_study(a, *map(math.radians, data), CRIT_NS)
            out += [f"### {shape}-shaped, theta0 = {data[0]:g} deg, theta1 = {data[1]:g} deg, alpha = {a:.4g} "
                    f"(reference: {res['reference']})", "",
                    "| N | " + " | ".join(CRITERIA) + " |", "|---:|" + "---:|" * len(CRITERIA)]
            for k, N in enumerate(CRIT_NS):
                cells = [f"{fmt(res[c][k]['H'])}{'*' if res[c][k]['two_sided'] else ''}" for c in CRITERIA]
                out.append(f"| {N} | " + " | ".join(cells) + " |")
            out.append("| rate | " + " | ".join(fmt(rate(res[c], "H"), ".2f") for c in CRITERIA) + " |")
            out.append("| monotone | " + " | ".join("yes" if monotone(res[c]) else "no" for c in CRITERIA) + " |")
            out.append("")
            print(f"criteria: {shape}, alpha = {a:.4g} done", flush=True)
    out += ["Columns: `energy` the minimum energy (87)/(89)/(110) (the default of `dlac solve`); "
            "`limit_paper` the member nearest the smooth LAC among the paper's members only (the "
            "`limit` criterion before the two-sided S-dLAC); `limit` the same over every member; "
            "`two_sided` the two-sided S-dLAC (112) where there is one, else the minimum energy.", "",
            "**Decision (the default for `dlac spline` and the viewer): `two_sided`.**  On C data "
            "every criterion picks the same member and converges like 1/N.  On S data the "
            "minimum-energy member does not converge (rate ~0: it heads to the equal-radius biarc, "
            "docs/two_sided_s.md), `limit_paper` converges like 1/N but needs a smooth LAC per "
            "problem and is not monotone in N in general (issue 26), while `two_sided` converges "
            "like 1/N, monotonically, is continuous in the data (docs/two_sided_s.md, \"In the "
            "pipeline\") and needs no smooth LAC; `limit` mostly takes the two-sided member too "
            "(`*`).  Where no two-sided member exists (0 <= alpha <= 1, where no smooth S-LAC "
            "exists either) `two_sided` is the minimum energy.  This is a recommendation: the "
            "spline's and the viewer's defaults are not changed here.", ""]
    return out + [END]


def write_criteria(path: Path) -> None:
    text = path.read_text() if path.exists() else ""
    section = "\n".join(criteria_section())
    if BEGIN in text and END in text:
        text = text[:text.index(BEGIN)] + section + text[text.index(END) + len(END):]
    else:
        text = text.rstrip("\n") + "\n\n" + section + "\n"
    write_bytes_atomic(path, text.encode())


def plot(c_res, s_res, path: Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.4))
    for a in ALPHAS:
        rows = c_res[a]
        N = [r["N"] for r in rows]
        l, = ax1.loglog(N, [r["H"] for r in rows], "o-", ms=3, label=f"alpha = {a:g}")
        ax1.loglog(N, [r["H_shift"] for r in rows], "s--", ms=3, color=l.get_color())
        rows = s_res[a]
        N = [r["N"] for r in rows]
        if "H_limit" in rows[0]:
            ax2.loglog(N, [r["H_limit"] for r in rows], "o-", ms=3, color=l.get_color(), label=f"alpha = {a:g}")
        ax2.loglog(N, [r["H_energy_biarc"] for r in rows], "^:", ms=3, color=l.get_color())
    ax1.set_title("C: to the LAC (solid), to the LAC with tangents widened by kappa/2 (dashed)", fontsize=8)
    ax2.set_title("S: limit member to the LAC (solid), min-energy member to the biarc (dotted)", fontsize=8)
    from matplotlib.ticker import NullFormatter
    for ax, lines in ((ax1, ((1, 0.23 * 10), (2, 0.028 * 100))), (ax2, ((1, 0.2 * 20),))):
        n = np.array([10.0, 640.0])
        for order, c in lines:
            ax.loglog(n, c / n ** order, color="0.6", lw=0.8)
            ax.text(n[-1], c / n[-1] ** order, f" N^-{order}", fontsize=7, color="0.4", va="center")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("N")
        ax.set_ylabel("Hausdorff distance (chord = 1)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    import io
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    write_bytes_atomic(path, buf.getvalue())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "docs"))
    ap.add_argument("--quick", action="store_true", help="N up to 160 only")
    ap.add_argument("--criteria", action="store_true", help="only the section 'By criterion' of convergence.md")
    args = ap.parse_args(argv)
    if args.criteria:
        write_criteria(Path(args.out) / "convergence.md")
        print(f"wrote the criteria section of {Path(args.out) / 'convergence.md'}")
        return
    cn = [n for n in C_NS if not args.quick or n <= 160]
    sn = [n for n in S_NS if not args.quick or n <= 160]
    c_res = {a: c_study(a, *map(math.radians, C_DATA), cn) for a in ALPHAS}
    s_res = {a: s_study(a, *map(math.radians, S_DATA), sn) for a in ALPHAS}
    out = Path(args.out)
    lines = ["# Convergence dLAC -> LAC (generated by scripts/convergence.py)", "",
             "H: Hausdorff distance between the dLAC polyline and the smooth LAC solving the same G1 "
             "problem (lacg1); H_shift: to the smooth LAC whose end tangents are widened by kappa/2; "
             "b = log(q_N/q_0) against the smooth log(q_end/q_start).", ""]
    lines += c_section(c_res) + s_section(s_res)
    old = (out / "convergence.md").read_text() if (out / "convergence.md").exists() else ""
    if BEGIN in old and END in old:                       # the criteria section: kept (--criteria rewrites it)
        lines += [old[old.index(BEGIN):old.index(END) + len(END)]]
    write_bytes_atomic(out / "convergence.md", ("\n".join(lines) + "\n").encode())
    plot(c_res, s_res, out / "convergence.png")
    print(f"wrote {out / 'convergence.md'} and {out / 'convergence.png'}")


if __name__ == "__main__":
    main()
