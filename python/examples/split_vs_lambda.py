"""The entrainment-reorientation split against the run length: D_rr/D_total,
D_entr/D_total and residual/D_total for beta = -2, -1, 1, 2 and lam from 10 a to 1000 a
(open space, a = V = 1), each point one stir.split at a coarse error (SAMPLES chains, the
default capture weights; docs/split.md has the tables). Error bars are one standard error
(of the ratio, the two errors taken as independent). About 35 s on 2 cores.

    pip install ./python matplotlib
    python python/examples/split_vs_lambda.py [out.png]   # default out/split_python.png
"""

import os
import sys
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import stir  # noqa: E402

BETAS = (-2.0, -1.0, 1.0, 2.0)
LAMS = (10.0, 40.0, 200.0, 1000.0)
SAMPLES = 2e4


def ratio_err(num, num_se, den, den_se):
    """num/den and its standard error (independent errors; a coarse bar)."""
    r = num / den
    return r, abs(r) * np.hypot(num_se / num if num else 0.0, den_se / den)


def main(path: str = "out/split_python.png") -> None:
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    t0 = time.monotonic()
    parts = ("d_rr", "d_entr", "residual")
    res = {b: {p: [] for p in parts} for b in BETAS}
    for b in BETAS:
        for lam in LAMS:
            s = stir.split(beta=b, lam=lam, samples=SAMPLES, seed=1)
            for p in parts:
                res[b][p].append(ratio_err(getattr(s, p), getattr(s, p + "_stderr") or 0.0,
                                           s.d_total, s.d_total_stderr or 0.0))
    wall = time.monotonic() - t0
    fig, axes = plt.subplots(1, 3, figsize=(12, 4.2), sharex=True)
    colors = {-2.0: "tab:blue", -1.0: "tab:cyan", 1.0: "tab:orange", 2.0: "tab:red"}
    titles = {"d_rr": "D_rr / D_total (reorientation)",
              "d_entr": "D_entr / D_total (entrainment)",
              "residual": "residual / D_total"}
    for ax, p in zip(axes, parts):
        for b in BETAS:
            y = np.array([v for v, _ in res[b][p]])
            e = np.array([e for _, e in res[b][p]])
            # Pullers as large open squares under the pushers' small dots: the split is
            # nearly even in beta, so the two coincide.
            ax.errorbar(LAMS, y, yerr=e, color=colors[b], marker="o" if b > 0 else "s",
                        ms=4 if b > 0 else 9, mfc="none" if b < 0 else colors[b],
                        ls="-" if b > 0 else "--", capsize=2,
                        label=f"β = {b:g} ({'pusher' if b > 0 else 'puller'})")
        ax.axhline(0.0, color="gray", lw=0.6, ls=":")
        ax.set_xscale("log")
        ax.set_xlabel("λ/a (mean run length)")
        ax.set_title(titles[p], fontsize=10)
    axes[0].set_ylabel("fraction of D_total")
    axes[0].legend(fontsize=8)
    fig.suptitle("Split D_total = D_rr + D_entr + residual in open space (stir.split); "
                 "β and −β coincide", fontsize=11)
    fig.text(0.005, 0.01, f"{len(BETAS) * len(LAMS)} points, {SAMPLES:g} chains each, "
             f"{wall:.0f} s", fontsize=7, color="gray")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path} ({wall:.1f} s of estimates)")


if __name__ == "__main__":
    main(*sys.argv[1:])
