"""The collapse figure: D/D_bulk against lam/L for boxes L = 250 and 500, both box
conventions (periodic and antipodal), point dipoles (exclusion 0, so lam/L is the only scale),
beta = 2, a = V = 1 -- the sweep of scenarios/collapse.toml at a coarser error (2% instead of
0.3%), 52 points. The dash-dotted line is the README's large-lam/L antipodal tail 0.23 L/lam.

    pip install ./python matplotlib
    python python/examples/collapse.py [out.png]    # default out/collapse_python.png
                                                    # (docs/python_collapse.png: about 35 s)
"""

import os
import sys
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import stir  # noqa: E402


def main(path: str = "out/collapse_python.png") -> None:
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    t0 = time.monotonic()
    s = stir.scan(beta=2, box=[250, 500], bc=["periodic", "antipodal"], x_from=0.01,
                  x_to=10, points=13, exclusion=0, rel_error=2e-2, seed=1)
    wall = time.monotonic() - t0
    fig, ax = plt.subplots(figsize=(7, 4.8))
    colors = {"periodic": "tab:blue", "antipodal": "tab:red"}
    markers = {250.0: "o", 500.0: "s"}
    for bc in ("periodic", "antipodal"):
        for side in (250.0, 500.0):
            k = (s.bc == bc) & (s.box == side)
            # L = 500 as large open squares round L = 250's small dots: the two collapse.
            ax.errorbar(s.x[k], s.ratio[k], yerr=s.ratio_stderr[k], color=colors[bc],
                        marker=markers[side], ms=9 if side == 500.0 else 4,
                        mfc="none" if side == 500.0 else colors[bc],
                        ls="-" if side == 250.0 else "--", capsize=2,
                        label=f"{bc}, L = {side:g}")
    ax.axhline(1.0, color="gray", lw=0.8, ls=":", label="D_bulk")
    x = np.logspace(0, 1, 20)
    ax.plot(x, 0.23 / x, color="k", lw=0.8, ls="-.", label="0.23 L/λ (antipodal tail)")
    ax.set_xscale("log")
    ax.set_xlabel("λ/L (run length / box side)")
    ax.set_ylabel("D/D_bulk")
    ax.set_title("Collapse of D/D_bulk onto g(λ/L): L = 250 and 500 coincide\n"
                 "(β = 2, point dipoles)", fontsize=11)
    ax.legend(fontsize=8)
    ax.text(0.01, 0.02, f"stir.scan, rel_error 2%, {s.ratio.size} points, {wall:.0f} s",
            transform=ax.transAxes, fontsize=7, color="gray")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f"wrote {path} ({wall:.1f} s of estimates)")


if __name__ == "__main__":
    main(*sys.argv[1:])
