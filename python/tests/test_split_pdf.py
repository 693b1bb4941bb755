import numpy as np
import pytest

import stir
from conftest import cli, csv_rows, same_but_wall


def test_split_sums_and_matches_the_cli(stir_bin):
    r = stir.split(beta=2, lam=30, samples=2e4, seed=4)
    assert r.d_total == pytest.approx(r.d_rr + r.d_entr + r.residual, rel=1e-9)
    for e in (r.d_total_stderr, r.d_rr_stderr, r.residual_stderr):
        assert e is not None and e > 0
    [a] = csv_rows(cli(stir_bin, "split", "--beta", "2", "--lambda", "30", "--samples", "2e4",
                       "--seed", "4", "--csv", "--quiet"))
    for k in ("d_total", "d_total_stderr", "d_rr", "d_entr", "residual", "residual_stderr"):
        assert float(a[k]) == getattr(r, k), k
    assert int(a["samples"]) == r.samples


def test_split_errors_name_the_keyword():
    with pytest.raises(stir.SceneError, match="near_radius"):
        stir.split(beta=2, lam=30, near_radius=-1)
    with pytest.raises(stir.SceneError, match="tolerance"):
        stir.split(beta=2, lam=30, tolerance=2.0)


def test_pdf_arrays_and_bits_equal_to_the_cli(stir_bin):
    p = stir.pdf(beta=2, lam=100, t=[100, 1000], samples=2e4, seed=2)
    n = p.t.size
    assert n > 0 and all(a.shape == (n,) for a in (p.x, p.p_x, p.p_x_stderr, p.density,
                                                   p.density_stderr))
    assert set(np.unique(p.t)) == {100.0, 1000.0}
    rows = csv_rows(cli(stir_bin, "pdf", "--beta", "2", "--lambda", "100", "--t", "100,1000",
                        "--samples", "2e4", "--seed", "2", "--csv", "--quiet"))
    assert len(rows) == n
    for i, row in enumerate(rows):
        for k in ("t", "x", "p_x", "p_x_stderr", "density", "density_stderr"):
            assert float(row[k]) == getattr(p, k)[i], (i, k)
    # An exceedance falls with x at each time (checked where it is resolved, P > 1e-4: the far
    # tail carries the inversion's own ~1e-7 ripple), starts near 1, and the spread grows with
    # t.
    for t in (100.0, 1000.0):
        px, se = p.p_x[p.t == t], p.p_x_stderr[p.t == t]
        core = px > 1e-4
        assert np.all(np.diff(px[core]) <= 4 * se[core][1:])
        assert 0.9 < px[0] <= 1 + 4 * se[0]
    v = [tp["var_x"] for tp in p.times]
    assert v[1] > v[0] > 0


def test_pdf_errors():
    with pytest.raises(stir.SceneError, match="t = -1"):
        stir.pdf(beta=2, lam=100, t=[-1])
    with pytest.raises(stir.SceneError, match="horizon"):
        stir.pdf(beta=2, lam=100, t=[100], horizon=10)
    with pytest.raises(stir.SceneError, match="x = "):
        stir.pdf(beta=2, lam=100, t=[100], x=[0.0])
    with pytest.raises(stir.TooMuchWork):
        stir.pdf(beta=2, lam=100, t=[100], samples=1e13)
