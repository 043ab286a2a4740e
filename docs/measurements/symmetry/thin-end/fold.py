#!/usr/bin/env python3
"""The fold's angle and the mirror asymmetry of relaxed d-cone states (state.vtu, ASCII).

fold angle: the azimuth of the lifted flap outside the ring, arg Σ w e^{iθ} over the points
at rest radius > 1.2 R, w = max(0, −z − 0.06 R) (the flap hangs below the contact ring's
flank, which sits near z = −0.05 R there); 0 is the lattice's mirror line along +x.
asymmetry: max over points of |x − M x(partner)|, the partner the point's mirror image
(X, Y) → (X, −Y) in the rest lattice, M the mirror y → −y; a rigid turn by δ about the
axis shows as δ·r, so the largest value sits at the rim of the sheet (r = 1.77 R).
Usage: fold.py STATE.vtu [STATE.vtu …]
"""
import re
import sys

import numpy as np


def arrays(path):
    text = open(path).read()
    out = {}
    for m in re.finditer(r'<DataArray[^>]*Name="([^"]+)"[^>]*NumberOfComponents="3"[^>]*format="ascii">(.*?)</DataArray>', text, re.S):
        out[m.group(1)] = np.array(m.group(2).split(), float).reshape(-1, 3)
    m = re.search(r'<Points>\s*<DataArray[^>]*format="ascii">(.*?)</DataArray>', text, re.S)
    out["x"] = np.array(m.group(1).split(), float).reshape(-1, 3)
    return out


def main():
    print("state\tfold angle (deg)\tmax mirror asymmetry (R)\tat rest radius (R)")
    for path in sys.argv[1:]:
        a = arrays(path)
        rest, x = a["rest_position"], a["x"]
        r = np.hypot(rest[:, 0], rest[:, 1])
        flap = r > 1.2
        w = np.maximum(0.0, -x[flap, 2] - 0.06)
        angle = np.degrees(np.angle((w * np.exp(1j * np.arctan2(x[flap, 1], x[flap, 0]))).sum()))
        index = {(round(p, 9), round(q, 9)): i for i, (p, q) in enumerate(rest[:, :2])}
        partner = np.array([index[(round(p, 9), round(-q, 9))] for p, q in rest[:, :2]])
        dev = np.linalg.norm(x - x[partner] * [1.0, -1.0, 1.0], axis=1)
        print(f"{path}\t{angle:.2f}\t{dev.max():.2e}\t{r[dev.argmax()]:.3f}")


if __name__ == "__main__":
    main()
