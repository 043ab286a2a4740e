# The README's intermediate fit values, recomputed from the committed study tables
# (docs/studies/*/results.csv): least-squares log–log slopes with standard errors from the
# residuals, as `thinsheet figures` fits them, on subsets of the cases.
#   python3 docs/measurements/fits-by-subset.py > docs/measurements/fits-by-subset.txt
import csv, math, os
here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "studies")

def rows(study):
    with open(os.path.join(here, study, "results.csv")) as f:
        return [r for r in csv.DictReader(f) if r["state"] == "converged"]

def fit(xs, ys):
    lx, ly = [math.log(x) for x in xs], [math.log(y) for y in ys]
    n = len(lx); mx, my = sum(lx) / n, sum(ly) / n
    sxx = sum((x - mx) ** 2 for x in lx); sxy = sum((x - mx) * (y - my) for x, y in zip(lx, ly))
    k = sxy / sxx; ssr = sum((y - my - k * (x - mx)) ** 2 for x, y in zip(lx, ly))
    se = math.sqrt(ssr / (n - 2) / sxx) if n > 2 else float("nan")
    return k, se

print("fig. 3 (docs/studies/fig3-dcone): ratio against h/R, the first k thicknesses (thickest first)")
f3 = rows("fig3-dcone")
for eps in ("0.1", "0.15"):
    s = sorted((float(r["r_over_h"]), float(r["ratio"])) for r in f3 if r["loading.deflection"] == eps)
    for k in range(3, len(s) + 1):
        slope, se = fit([1 / a for a, _ in s[:k]], [b for _, b in s[:k]])
        print(f"  eps {eps}: over {k} (R/h {s[0][0]:g}–{s[k-1][0]:g}): slope {slope:.3f} ± {se:.3f}")
    for (a0, b0), (a1, b1) in zip(s, s[1:]):
        print(f"  eps {eps}: local slope R/h {a0:g} → {a1:g}: {math.log(b0 / b1) / math.log(a1 / a0):.3f}")

print("fig. 4 (docs/studies/fig4-ccone): c-cone ratio against X = (R/h)^5/2 F/(YR²)")
f4 = rows("fig4-ccone")
X = lambda r: float(r["radius_over_thickness"]) ** 2.5 * float(r["force"])
for col, label in (("ratio", "one sector"), ("sector_ratio_mean", "mean of 8 sectors")):
    slope, se = fit([X(r) for r in f4], [float(r[col]) for r in f4])
    sub = [r for r in f4 if r["force_over_kappa"] != "8"]
    s2, se2 = fit([X(r) for r in sub], [float(r[col]) for r in sub])
    print(f"  {label}: all {len(f4)}: {slope:.3f} ± {se:.3f}; without F = 8 κ/R ({len(sub)}): {s2:.3f} ± {se2:.3f}")
for rh in sorted({r["r_over_h"] for r in f4}, key=float):
    sub = [r for r in f4 if r["r_over_h"] == rh]
    slope, se = fit([float(r["force"]) for r in sub], [float(r["ratio"]) for r in sub])
    print(f"  R/h {rh}: ratio ∝ F^{slope:.3f} ± {se:.3f} over {len(sub)} forces")
for col, xf, label in (("depth_d", lambda r: float(r["radius_over_thickness"]) ** 1.5 * float(r["force"]), "fig. 6: d against (R/h)^3/2 F/(YR)"),
                       ("width_b", lambda r: math.sqrt(float(r["thickness"])), "fig. 7: b against √(hR)")):
    slope, se = fit([xf(r) for r in f4], [float(r[col]) for r in f4])
    sub = [r for r in f4 if r["force_over_kappa"] != "8"]
    s2, se2 = fit([xf(r) for r in sub], [float(r[col]) for r in sub])
    print(f"  {label}: all: {slope:.3f} ± {se:.3f}; without F = 8 κ/R: {s2:.3f} ± {se2:.3f}")

# The fig. 3 series with its thin end resolved: the paper-lattice cases whose rim band spans
# ≥ 5 rim spacings (docs/studies/fig3-dcone) and the cases of the resolved study
# (docs/studies/fig3-dcone-resolved, lattices holding b at 5.8 spacings, 4.2–5.8 measured)
# that ended in the one-fold d-cone (one lifted region).
if os.path.exists(os.path.join(here, "fig3-dcone-resolved", "results.csv")):
    print("fig. 3, thin end resolved: paper-lattice cases with b ≥ 5 rim spacings + docs/studies/fig3-dcone-resolved")
    res = rows("fig3-dcone-resolved")
    for eps in ("0.1", "0.15"):
        thick = [(float(r["r_over_h"]), float(r["ratio"]), "paper") for r in f3
                 if r["loading.deflection"] == eps and float(r["b_over_spacing"]) >= 5.0]
        # One-fold d-cones only: a case that ended in a many-fold state has no rim band to read.
        thin = [(float(r["r_over_h"]), float(r["ratio"]), "resolved") for r in res
                if r["loading.deflection"] == eps and r["lifted_regions"] == "1"]
        pts = sorted(thick + thin)
        slope, se = fit([1 / a for a, _, _ in pts], [b for _, b, _ in pts])
        print(f"  eps {eps}: {len(pts)} cases, R/h {pts[0][0]:g}–{pts[-1][0]:g}: slope {slope:.3f} ± {se:.3f}  "
              + ", ".join(f"{a:g}: {b:.4f} ({w})" for a, b, w in pts))
        for (a0, b0, _), (a1, b1, _) in zip(pts, pts[1:]):
            print(f"    local slope R/h {a0:g} → {a1:g}: {math.log(b0 / b1) / math.log(a1 / a0):.3f}")

# The same series with two changes (2026-12-18): case 005's one-fold state from the
# continuation study (docs/studies/fig3-dcone-3464-continued, case 002) in place of the
# study's many-fold one, and the rim ratio read two ways — the paper's one sector at 5π/6
# from the fold, and the mean of the three sectors at 120°–165° from it (sectors.json's first
# three: 150°, −165°, −120°). At ε = 0.15 on the auto lattices the 5π/6 sector lands on a
# lattice-phase spike (the six sectors 60° apart sample the same rows): its neighbours 15°
# and 30° away read 9–30% lower.
import json
def sectors(study, case_dir):
    with open(os.path.join(here, study, "cases", case_dir, "sectors.json")) as f:
        return json.load(f)["ratios"]
cont = os.path.join(here, "fig3-dcone-3464-continued", "results.csv")
if os.path.exists(cont):
    print("fig. 3, thin end resolved, with the continued one-fold case 005; one sector (5π/6) and the back mean (three sectors 120°–165°)")
    extra = [r for r in rows("fig3-dcone-3464-continued") if r["loading.deflection"] == "0.15"]
    for eps in ("0.1", "0.15"):
        pts = [(float(r["r_over_h"]), "fig3-dcone", r["dir"]) for r in f3
               if r["loading.deflection"] == eps and float(r["b_over_spacing"]) >= 5.0]
        pts += [(float(r["r_over_h"]), "fig3-dcone-resolved", r["dir"]) for r in res
                if r["loading.deflection"] == eps and r["lifted_regions"] == "1"]
        if eps == "0.15":
            pts += [(float(r["r_over_h"]), "fig3-dcone-3464-continued", r["dir"]) for r in extra]
        pts.sort()
        one = [sectors(s, d)[0] for _, s, d in pts]
        back = [sum(sectors(s, d)[:3]) / 3 for _, s, d in pts]
        for label, ys in (("5π/6", one), ("back mean", back)):
            slope, se = fit([1 / a for a, _, _ in pts], ys)
            print(f"  eps {eps} {label}: {len(pts)} cases, R/h {pts[0][0]:g}–{pts[-1][0]:g}: slope {slope:.3f} ± {se:.3f}  "
                  + ", ".join(f"{a:g}: {y:.4f}" for (a, _, _), y in zip(pts, ys)))
            print("    local slopes: " + ", ".join(f"{math.log(y0 / y1) / math.log(a1 / a0):.3f}"
                  for (a0, _, _), (a1, _, _), y0, y1 in zip(pts, pts[1:], ys, ys[1:])))
