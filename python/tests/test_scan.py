import pathlib

import numpy as np
import pytest

import stir
from conftest import cli, csv_rows, same_but_wall

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_scan_boxes_bitwise_equal_to_the_cli(stir_bin, tmp_path):
    s = stir.scan(beta=2, box=[100, 150], bc=["periodic", "antipodal"], x_from=0.1, x_to=1.0,
                  points=2, samples=2e4, seed=5)
    assert s.ratio.shape == (8,) and set(s.bc) == {"periodic", "antipodal"}
    assert np.allclose(s.x, s.lam / s.box, rtol=1e-12)
    # Nesting order: bc, then box, then lam/L.
    assert list(s.bc[:4]) == ["periodic"] * 4 and list(s.box[:4]) == [100, 100, 150, 150]
    assert np.allclose(s.x[:2], [0.1, 1.0])
    cli(stir_bin, "scan", "--box", "100,150", "--bc", "periodic,antipodal", "--from", "0.1",
        "--to", "1", "--points", "2", "--samples", "2e4", "--seed", "5", "--out",
        str(tmp_path / "scan"), "--quiet")
    a = csv_rows((tmp_path / "scan" / "scan.csv").read_text())
    b = csv_rows(s.csv)
    assert len(a) == len(b) == 8
    for ra, rb in zip(a, b):
        same_but_wall(ra, rb)
    for i, row in enumerate(a):
        assert float(row["ratio"]) == s.ratio[i] and float(row["d"]) == s.d[i]
        assert int(row["samples"]) == s.samples[i]


def test_open_space_scan_reproduces_the_readme_exclusion_factor():
    # Regression on the README's figures: with ε = a, D/D_bulk = I(a/λ)/I(0) = 0.300 at
    # λ = a and 0.9973 at λ = 1000 a (given to 3 and 4 digits: half a unit of rounding added).
    s = stir.scan(beta=2, values=[1.0, 1000.0], samples=2e5, seed=2)
    assert np.all(np.isinf(s.box)) and list(s.bc) == ["unbounded"] * 2
    assert np.allclose(s.x, [1.0, 1000.0]) and np.array_equal(s.lam, [1.0, 1000.0])
    assert abs(s.ratio[0] - 0.300) < 4 * s.ratio_stderr[0] + 0.0005
    assert abs(s.ratio[1] - 0.9973) < 4 * s.ratio_stderr[1] + 0.00005


def test_run_of_a_scan_scene_is_bitwise_the_cli_run(stir_bin, tmp_path):
    scene = ROOT / "tests" / "golden" / "scenes" / "scan_small.toml"
    r = stir.run(stir.Scene.from_toml(scene), out=tmp_path / "py")
    # [measure.drr] gives the sweep its stopping rule; it is not run alone.
    assert r.drr is None and r.scan is not None and r.scan.ratio.shape == (6,)
    cli(stir_bin, "run", str(scene), "--out", str(tmp_path / "cli"), "--quiet")
    a = csv_rows((tmp_path / "cli" / "scan.csv").read_text())
    b = csv_rows((tmp_path / "py" / "scan.csv").read_text())
    assert len(a) == len(b) == 6
    for ra, rb in zip(a, b):
        same_but_wall(ra, rb)
    assert [float(row["ratio"]) for row in a] == list(r.scan.ratio)
    for name in ("scan.svg", "scene.toml"):
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes()
    assert (tmp_path / "py" / "manifest.toml").is_file()


def test_scan_errors_name_the_keyword():
    with pytest.raises(stir.SceneError, match="x_from = -1"):
        stir.scan(x_from=-1)
    with pytest.raises(stir.SceneError, match="x_to = 0.001"):
        stir.scan(x_to=1e-3)
    # A grid end beyond the validator's limit on λ is named by its keyword.
    with pytest.raises(stir.SceneError, match="x_to = 1e13: the run length"):
        stir.scan(x_to=1e13)
    with pytest.raises(stir.SceneError, match=r"points = 0: must be an integer in \[1, 10000\]"):
        stir.scan(points=0)
    with pytest.raises(stir.SceneError, match="box = -5"):
        stir.scan(box=[-5])
    with pytest.raises(stir.SceneError, match="bc"):
        stir.scan(box=[100], bc=["sphere"])
    with pytest.raises(stir.SceneError, match="values = -2"):
        stir.scan(values=[1, -2])
    with pytest.raises(stir.SceneError, match="either values or x_from"):
        stir.scan(values=[1], points=3)
    with pytest.raises(stir.SceneError, match="infinite"):
        stir.scan(run_law="infinite", values=[1])
    with pytest.raises(stir.TooMuchWork, match="force=True"):
        stir.scan(box=[100], values=[1e6])
    with pytest.raises(TypeError, match="lam"):
        stir.scan(lam=3)
