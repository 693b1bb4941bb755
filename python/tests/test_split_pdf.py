import pathlib

import numpy as np
import pytest

import stir
from conftest import cli, csv_rows, same_but_wall

ROOT = pathlib.Path(__file__).resolve().parents[2]


# The columns of `stir split --csv` and their SplitResult attributes.
SPLIT_COLUMNS = {
    "beta": "beta", "lambda": "lam", "near_radius": "near_radius", "samples": "samples",
    "capture_weight": "capture", "shell_weight": "shell",
    **{k: k for k in ("d_total", "d_rr", "d_entr", "residual", "d_ride", "d_ride_lag")},
    **{k + "_stderr": k + "_stderr"
       for k in ("d_total", "d_rr", "d_entr", "residual", "d_ride", "d_ride_lag")},
}


def same_split(row: dict, r) -> None:
    """The binary's CSV row is the result's `csv` (every column but the wall time), and each
    numeric column equals the result's attribute."""
    [mine] = csv_rows(r.csv)
    same_but_wall(row, mine)
    for col, attr in SPLIT_COLUMNS.items():
        assert float(row[col]) == getattr(r, attr), col


def test_split_sums_and_matches_the_cli(stir_bin):
    r = stir.split(beta=2, lam=30, samples=2e4, seed=4)
    assert r.d_total == pytest.approx(r.d_rr + r.d_entr + r.residual, rel=1e-9)
    for e in (r.d_total_stderr, r.d_rr_stderr, r.residual_stderr):
        assert e is not None and e > 0
    # β = 2 has a closed-streamline region: the default draws capture components.
    assert 0 < r.capture <= 0.9 and r.capture_drawn > 0 and r.d_ride > 0
    [a] = csv_rows(cli(stir_bin, "split", "--beta", "2", "--lambda", "30", "--samples", "2e4",
                       "--seed", "4", "--csv", "--quiet"))
    same_split(a, r)


@pytest.mark.parametrize(
    "kw, flags",
    [
        (dict(capture=0, shell=0), ["--capture", "0", "--shell", "0"]),
        (dict(capture=0.3, shell=0.2, shell_width=0.2),
         ["--capture", "0.3", "--shell", "0.2", "--shell-width", "0.2"]),
        (dict(shell=0.1), ["--shell", "0.1"]),
    ],
)
def test_split_capture_keywords_match_the_cli_flags(stir_bin, kw, flags):
    r = stir.split(beta=2, lam=30, samples=4e3, seed=6, **kw)
    [a] = csv_rows(cli(stir_bin, "split", "--beta", "2", "--lambda", "30", "--samples", "4e3",
                       "--seed", "6", "--csv", "--quiet", *flags))
    same_split(a, r)
    for k, v in kw.items():
        assert getattr(r, k) == v
    if kw.get("capture") == 0 and kw.get("shell") == 0:
        assert r.capture_drawn == 0 and r.capture_runs == 0


def test_split_errors_name_the_keyword():
    with pytest.raises(stir.SceneError, match="near_radius"):
        stir.split(beta=2, lam=30, near_radius=-1)
    with pytest.raises(stir.SceneError, match="tolerance"):
        stir.split(beta=2, lam=30, tolerance=2.0)
    with pytest.raises(stir.SceneError, match=r"capture = 0.95: must be a number in \[0, 0.9\]"):
        stir.split(beta=2, lam=30, capture=0.95)
    with pytest.raises(stir.SceneError, match=r"shell = -0.1: must be a number in \[0, 0.9\]"):
        stir.split(beta=2, lam=30, shell=-0.1)
    with pytest.raises(stir.SceneError, match="shell = 0.5: must be at most 0.9 minus capture"):
        stir.split(beta=2, lam=30, capture=0.5, shell=0.5)
    with pytest.raises(stir.SceneError, match=r"shell_width = 1: must be a number in \(0, 1\)"):
        stir.split(beta=2, lam=30, shell_width=1)
    with pytest.raises(stir.SceneError, match="capture = 'x': must be a number"):
        stir.split(beta=2, lam=30, capture="x")


def test_run_of_a_split_sweep_is_bitwise_the_cli_run(stir_bin, tmp_path):
    # Four points (two β, two λ): each point draws from a block range of its own, as the
    # binary's sweep does.
    scene = ROOT / "tests" / "golden" / "scenes" / "split_sweep.toml"
    r = stir.run(stir.Scene.from_toml(scene), out=tmp_path / "py")
    assert len(r.split) == 4 and len({s.d_total for s in r.split}) == 4
    cli(stir_bin, "run", str(scene), "--out", str(tmp_path / "cli"), "--quiet")
    rows = csv_rows((tmp_path / "cli" / "split.csv").read_text())
    assert len(rows) == 4
    for row, s in zip(rows, r.split):
        same_split(row, s)
    for row, mine in zip(rows, csv_rows((tmp_path / "py" / "split.csv").read_text())):
        same_but_wall(row, mine)
    for name in ("split.svg", "scene.toml"):
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes()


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
            if row[k] == "":
                # Below the floor: an empty cell in the CSV, masked here.
                assert np.ma.getmaskarray(getattr(p, k))[i], (i, k)
            else:
                assert float(row[k]) == getattr(p, k)[i], (i, k)
    assert np.all(np.ma.compressed(p.p_x) >= p.floor)
    # An exceedance falls with x at each time (checked where it is resolved, P > 1e-4: the far
    # tail carries the inversion's own ~1e-7 ripple), starts near 1, and the spread grows with
    # t.
    for t in (100.0, 1000.0):
        px, se = p.p_x[p.t == t], p.p_x_stderr[p.t == t]
        core = np.ma.filled(px, 0.0) > 1e-4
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
