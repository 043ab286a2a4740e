# The rim ratio every 7.5° around the back of the ring on the 206- and 287-ring states of the
# R/h = 866 held check (`thinsheet run rings-*/scene.toml`, then `analyze DIR --sectors 48`):
#   python3 table.py > table.txt
import json, math, os, sys
for d in sys.argv[1:] or [os.path.join(os.path.dirname(os.path.abspath(__file__)), x) for x in ("rings-206", "rings-287")]:
    r = json.load(open(d + "/rim.json"))
    c = r["buckled_region"]["center"]
    rows = sorted((math.degrees((a - c + math.pi) % (2 * math.pi) - math.pi), q) for a, q in zip(r["sector_centers"], r["sector_ratios"]))
    back = [(a, q) for a, q in rows if abs(a) >= 119.9]
    at = [q for a, q in back if abs(abs(a) - 150) < 1]
    others = [q for a, q in back if abs(abs(a) - 150) >= 1]
    m = sum(others) / len(others)
    sd = math.sqrt(sum((q - m) ** 2 for q in others) / (len(others) - 1))
    print(d, "fold", round(math.degrees(c), 1), "at ±150:", [round(q, 4) for q in at], f"others 120-180: {m:.4f} ± {sd:.4f}", "all back:", f"{sum(q for _, q in back) / len(back):.4f}")
    print("   ", " ".join(f"{a:.0f}:{q:.3f}" for a, q in back))
