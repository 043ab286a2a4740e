# The rim ratio every 7.5° around the ring (`thinsheet analyze DIR --sectors 48` on the
# relaxed states of docs/studies/fig3-dcone-resolved, cases 000–004, and of
# docs/studies/fig3-dcone-3464-continued, case 002), by angle from the lifted region's
# centre. Sectors 60° apart sample the same lattice rows.
#   python3 docs/measurements/sector-phase/table.py > docs/measurements/sector-phase/table.txt
import json, math, os
here = os.path.dirname(os.path.abspath(__file__))
for d in ("e10_1379", "e15_1379", "e10_2186", "e15_2186", "e10_3464", "e15_3464"):
    r = json.load(open(os.path.join(here, d, "rim.json")))
    c = r["buckled_region"]["center"]
    rows = sorted((math.degrees((a - c + math.pi) % (2 * math.pi) - math.pi), q, ct)
                  for a, q, ct in zip(r["sector_centers"], r["sector_ratios"], r["sector_c_tt"]))
    back = [(a, q, ct) for a, q, ct in rows if abs(a) >= 119.9]
    eps, rh = d[1:3], d[4:]
    print(f"eps 0.{eps}, R/h {rh} (fold at {math.degrees(c):.1f}°):")
    print("  angle  " + " ".join(f"{a:6.1f}" for a, _, _ in back))
    print("  ratio  " + " ".join(f"{q:6.3f}" for _, q, _ in back))
    print("  C_θθ   " + " ".join(f"{ct:6.3f}" for _, _, ct in back))
    at = [q for a, q, _ in back if abs(abs(a) - 150) < 1]
    others = [q for a, q, _ in back if abs(abs(a) - 150) >= 1]
    print(f"  at ±150°: {sum(at) / len(at):.3f}; the other back sectors (120°–180°): {sum(others) / len(others):.3f} ± "
          f"{math.sqrt(sum((q - sum(others) / len(others)) ** 2 for q in others) / (len(others) - 1)):.3f}")
