#!/usr/bin/env python3
"""docs/tails_near.svg: P(|dx| > x) at the paper's parameters with and without the near field.

Reads the prediction.csv of two `stir pdf --out` runs (docs/tails.md gives the commands) and
writes a log-log SVG by hand (no plotting library needed): P with its 1-sigma band, solid with
the near field, dashed with the far field alone; the rides' single-jump rate dotted. Values
below the inversion's floor are empty cells in prediction.csv and are not drawn.

    scripts/tails_near_figure.py NEAR_DIR FAR_DIR OUT.svg
"""
import csv
import math
import sys

W, H = 720, 480
L, R, T, B = 80, 200, 30, 60  # margins
X0, X1 = -2.0, 2.6  # log10 x
Y0, Y1 = -7.0, 0.2  # log10 P
COLORS = {1000.0: "#1f77b4", 10000.0: "#d62728"}


def px(lx):
    return L + (lx - X0) / (X1 - X0) * (W - L - R)


def py(ly):
    return T + (Y1 - ly) / (Y1 - Y0) * (H - T - B)


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def path_of(points):
    pts = [(px(math.log10(x)), py(math.log10(y))) for x, y in points if y > 0]
    pts = [(a, b) for a, b in pts if L <= a <= W - R and b <= H - B]
    return " ".join(("M" if i == 0 else "L") + f"{a:.1f},{b:.1f}" for i, (a, b) in enumerate(pts))


def runs(rs, t, key):
    """Contiguous runs of resolved points (a floor cell breaks the curve)."""
    out, cur = [], []
    for r in rs:
        if float(r["t"]) != t:
            continue
        if r.get(key, "") == "":
            if cur:
                out.append(cur)
            cur = []
            continue
        cur.append(r)
    if cur:
        out.append(cur)
    return out


def main(near_dir, far_dir, out):
    near, far = rows(near_dir + "/prediction.csv"), rows(far_dir + "/prediction.csv")
    s = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" '
         f'font-family="sans-serif" font-size="13">',
         f'<rect width="{W}" height="{H}" fill="white"/>']
    # Axes, grid, ticks.
    for e in range(int(math.ceil(X0)), int(math.floor(X1)) + 1):
        x = px(e)
        s.append(f'<line x1="{x:.1f}" y1="{T}" x2="{x:.1f}" y2="{H - B}" stroke="#ddd"/>')
        s.append(f'<text x="{x:.1f}" y="{H - B + 18}" text-anchor="middle">10<tspan dy="-6" '
                 f'font-size="10">{e}</tspan></text>')
    for e in range(int(math.ceil(Y0)), int(math.floor(Y1)) + 1):
        y = py(e)
        s.append(f'<line x1="{L}" y1="{y:.1f}" x2="{W - R}" y2="{y:.1f}" stroke="#ddd"/>')
        s.append(f'<text x="{L - 8}" y="{y + 4:.1f}" text-anchor="end">10<tspan dy="-6" '
                 f'font-size="10">{e}</tspan></text>')
    s.append(f'<rect x="{L}" y="{T}" width="{W - L - R}" height="{H - T - B}" fill="none" '
             f'stroke="black"/>')
    # λ and 2λ.
    for v, lab in ((100.0, "λ"), (200.0, "2λ")):
        x = px(math.log10(v))
        s.append(f'<line x1="{x:.1f}" y1="{T}" x2="{x:.1f}" y2="{H - B}" stroke="#888" '
                 f'stroke-dasharray="2,3"/>')
        s.append(f'<text x="{x + 3:.1f}" y="{T + 14}" fill="#555">{lab}</text>')
    # The floor.
    y = py(-6.0)
    s.append(f'<line x1="{L}" y1="{y:.1f}" x2="{W - R}" y2="{y:.1f}" stroke="#888" '
             f'stroke-dasharray="6,3"/>')
    s.append(f'<text x="{L + 4}" y="{y - 4:.1f}" fill="#555" font-size="11">inversion floor '
             f'1e-6</text>')
    for t, c in COLORS.items():
        for seg in runs(near, t, "p_x"):
            lo = [(float(r["x"]), float(r["p_x"]) - float(r["p_x_stderr"])) for r in seg]
            hi = [(float(r["x"]), float(r["p_x"]) + float(r["p_x_stderr"])) for r in seg]
            band = [(px(math.log10(x)), py(math.log10(max(y, 1e-9)))) for x, y in hi + lo[::-1]]
            s.append('<polygon points="' + " ".join(f"{a:.1f},{b:.1f}" for a, b in band) +
                     f'" fill="{c}" fill-opacity="0.2" stroke="none"/>')
            pts = [(float(r["x"]), float(r["p_x"])) for r in seg]
            s.append(f'<path d="{path_of(pts)}" fill="none" stroke="{c}" stroke-width="2"/>')
        rides = [(float(r["x"]), float(r["rate_rides"])) for r in near if float(r["t"]) == t]
        s.append(f'<path d="{path_of(rides)}" fill="none" stroke="{c}" stroke-width="1.5" '
                 f'stroke-dasharray="1,3"/>')
        for seg in runs(far, t, "p_x"):
            pts = [(float(r["x"]), float(r["p_x"])) for r in seg]
            s.append(f'<path d="{path_of(pts)}" fill="none" stroke="{c}" stroke-width="1.5" '
                     f'stroke-dasharray="7,4"/>')
    # Labels and legend.
    s.append(f'<text x="{(L + W - R) / 2:.0f}" y="{H - 18}" text-anchor="middle">x (a)</text>')
    s.append(f'<text x="20" y="{(T + H - B) / 2:.0f}" text-anchor="middle" '
             f'transform="rotate(-90 20 {(T + H - B) / 2:.0f})">P(|Δx| &gt; x)</text>')
    lx, ly = W - R + 12, T + 10
    items = [("t = 10³, near field", COLORS[1000.0], ""),
             ("t = 10³, far field only", COLORS[1000.0], "7,4"),
             ("t = 10³, rides' rate", COLORS[1000.0], "1,3"),
             ("t = 10⁴, near field", COLORS[10000.0], ""),
             ("t = 10⁴, far field only", COLORS[10000.0], "7,4"),
             ("t = 10⁴, rides' rate", COLORS[10000.0], "1,3")]
    for i, (lab, c, dash) in enumerate(items):
        y = ly + 20 * i
        d = f' stroke-dasharray="{dash}"' if dash else ""
        s.append(f'<line x1="{lx}" y1="{y}" x2="{lx + 26}" y2="{y}" stroke="{c}" '
                 f'stroke-width="2"{d}/>')
        s.append(f'<text x="{lx + 32}" y="{y + 4}" font-size="11">{lab}</text>')
    s.append(f'<text x="{lx}" y="{ly + 140}" font-size="11">β = 2, λ = 100 a fixed,</text>')
    s.append(f'<text x="{lx}" y="{ly + 156}" font-size="11">Φ = 1e-5, open space;</text>')
    s.append(f'<text x="{lx}" y="{ly + 172}" font-size="11">near: R = 5 a; far: ε = a</text>')
    s.append("</svg>")
    with open(out, "w") as f:
        f.write("\n".join(s) + "\n")


if __name__ == "__main__":
    main(*sys.argv[1:4])
