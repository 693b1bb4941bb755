import numpy as np
import pytest

import stir
from conftest import cli, csv_rows, same_but_wall


def test_scan_boxes_bitwise_equal_to_the_cli(stir_bin, tmp_path):
    s = stir.scan(beta=2, box=[100, 150], bc=["periodic", "antipodal"], x_from=0.1, x_to=1.0,
                  points=2, samples=2e4, seed=5)
    assert s.ratio.shape == (8,) and set(s.bc) == {"periodic", "antipodal"}
    assert np.allclose(s.x, s.lam / s.box, rtol=1e-12)
    cli(stir_bin, "scan", "--box", "100,150", "--bc", "periodic,antipodal", "--from", "0.1",
        "--to", "1", "--points", "2", "--samples", "2e4", "--seed", "5", "--out",
        str(tmp_path / "scan"), "--quiet")
    a = csv_rows((tmp_path / "scan" / "scan.csv").read_text())
    b = csv_rows(s.csv)
    assert len(a) == len(b) == 8
    for ra, rb in zip(a, b):
        same_but_wall(ra, rb)


def test_open_space_scan_reproduces_the_readme_exclusion_factor():
    # Regression on the README's figures: with ε = a, D/D_bulk = I(a/λ)/I(0) = 0.300 at
    # λ = a and 0.9973 at λ = 1000 a (given to 3 and 4 digits: half a unit of rounding added).
    s = stir.scan(beta=2, values=[1.0, 1000.0], samples=2e5, seed=2)
    assert np.all(np.isinf(s.box)) and list(s.bc) == ["unbounded"] * 2
    assert np.allclose(s.x, [1.0, 1000.0])
    assert abs(s.ratio[0] - 0.300) < 4 * s.ratio_stderr[0] + 0.0005
    assert abs(s.ratio[1] - 0.9973) < 4 * s.ratio_stderr[1] + 0.00005


def test_scan_errors():
    with pytest.raises(stir.SceneError, match="x_from"):
        stir.scan(x_from=-1)
    with pytest.raises(stir.SceneError, match="points"):
        stir.scan(points=0)
    with pytest.raises(stir.SceneError, match="box"):
        stir.scan(box=[-5])
    with pytest.raises(stir.SceneError, match="bc"):
        stir.scan(box=[100], bc=["sphere"])
