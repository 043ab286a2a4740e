# `run --stop-when-stable TOL` replayed on the committed frontier trajectories
# (docs/frontier/<scene>/trajectories.csv): the rule of frontier::observe::StableStop — stop
# once energy and rim ratio have each changed by < TOL (relative) between successive
# snapshots at least 1.2× apart in iterations, twice in a row — applied to the snapshots the
# frontier kept. Prints, per scene, configuration and TOL, where it stops, that as a share of
# the iterations the default tolerance needed, and the errors against the reference there.
#   python3 docs/measurements/stop-when-stable-replay.py > docs/measurements/stop-when-stable-replay.txt
import csv, math, os
GROWTH = 1.2
root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "frontier")
for scene in ("dcone", "dcone-thin", "ccone"):
    rows = list(csv.DictReader(open(os.path.join(root, scene, "trajectories.csv"))))
    configs = []
    for r in rows:
        if r["configuration"] not in configs:
            configs.append(r["configuration"])
    print(f"{scene}:")
    for c in configs:
        traj = [r for r in rows if r["configuration"] == c]
        met = next((int(r["iteration"]) for r in traj if r["met_default_tol"] == "true"), None)
        for tol in (1e-2, 1e-3):
            nxt, last, streak, stop = 0, None, 0, None
            for r in traj:
                it = int(r["iteration"])
                if it < nxt:
                    continue
                e, q = float(r["energy"]), float(r["ratio"])
                nxt = max(it + 1, math.ceil(it * GROWTH))
                if last is not None and all(map(math.isfinite, (e, q, last[0], last[1]))):
                    ch = max(abs((e - last[0]) / e), abs((q - last[1]) / q))
                    streak = streak + 1 if ch < tol else 0
                else:
                    streak = 0
                last = (e, q)
                if streak >= 2:
                    stop = r
                    break
            if stop is None:
                print(f"  {c:22s} TOL {tol:g}: never stable in the kept snapshots (default tolerance at {met})")
                continue
            it = int(stop["iteration"])
            share = f"{100 * it / met:.0f}% of the {met}" if met else "default tolerance never met"
            print(f"  {c:22s} TOL {tol:g}: stops at {it} ({share}); ratio error {abs(float(stop['error_ratio'])):.1e}, energy error {abs(float(stop['error_energy'])):.1e}")
