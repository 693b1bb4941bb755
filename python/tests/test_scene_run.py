import pathlib

import numpy as np
import pytest

import stir
from conftest import cli, csv_rows, same_but_wall

SCENE = """
version = 1
name = "tiny"
[swimmer]
beta = 2.0
run = { law = "fixed", length = 20.0 }
[domain]
bc = "periodic"
box = 60.0
[suspension]
swimmers = 30
[tracers]
count = 5
[effects]
far_field = { exclusion = 1.0 }
[measure.msd]
duration = 200.0
realizations = 4
[run]
seed = 9
"""

TINY = {
    "version": 1,
    "name": "tiny",
    "swimmer": {"beta": 2.0, "run": {"law": "fixed", "length": 20.0}},
    "domain": {"bc": "periodic", "box": 60.0},
    "suspension": {"swimmers": 30},
    "tracers": {"count": 5},
    "effects": {"far_field": {"exclusion": 1.0}},
    "measure": {"msd": {"duration": 200.0, "realizations": 4}},
    "run": {"seed": 9},
}


def test_quickstart_is_the_embedded_scene():
    q = stir.quickstart()
    assert q.name == "quickstart" and q.seed == 1
    assert q.measures == ["drr", "msd"]
    root = pathlib.Path(__file__).resolve().parents[2]
    assert stir.Scene.from_toml(root / "scenarios" / "quickstart.toml") == q


def test_toml_round_trip_text_path_and_dict(tmp_path):
    s = stir.Scene.from_toml(SCENE)
    assert stir.Scene.from_toml(s.to_toml()) == s
    f = tmp_path / "tiny.toml"
    f.write_text(SCENE)
    assert stir.Scene.from_toml(str(f)) == s
    assert stir.Scene.from_toml(f) == s
    assert stir.Scene.from_dict(TINY) == s
    assert s.with_run(seed=3).seed == 3 and s.seed == 9


@pytest.mark.parametrize(
    "text, words",
    [
        (SCENE.replace("beta = 2.0", "beta = 1e9"), ["swimmer.beta", "1e9"]),
        (SCENE.replace("box = 60.0", "box = -60.0"), ["domain.box"]),
        (SCENE.replace("count = 5", "count = 5\ncolour = 3"), ["colour"]),
        (SCENE.replace("[run]", "[run\n"), ["TOML"]),
    ],
)
def test_bad_scene_text_names_the_key(text, words):
    with pytest.raises(stir.SceneError) as e:
        stir.Scene.from_toml(text)
    for w in words:
        assert w in str(e.value), str(e.value)


def test_bad_scene_file_and_dict(tmp_path):
    with pytest.raises(stir.SceneError, match="no_such.toml"):
        stir.Scene.from_toml(str(tmp_path / "no_such.toml"))
    bad = {**TINY, "tracers": {"count": -5}}
    with pytest.raises(stir.SceneError, match="tracers.count"):
        stir.Scene.from_dict(bad)
    with pytest.raises(stir.SceneError, match="run.seed"):
        stir.Scene.from_toml(SCENE).with_run(seed=-1)


def test_run_tables_and_counters():
    r = stir.run(stir.Scene.from_toml(SCENE))
    m = r.msd
    assert r.drr is None and r.split is None
    n = m.t.size
    assert n > 2 and m.msd.shape == (n,) and m.msd_stderr.shape == (n,)
    assert np.all(np.diff(m.t) > 0) and np.all(m.msd >= 0)
    assert m.msd == pytest.approx(m.msd_x + m.msd_y + m.msd_z, rel=1e-12)
    assert m.realizations == 4 and m.counters["events"] > 0
    assert m.d is not None and m.d_stderr is not None and m.d_stderr > 0
    # Same seed, same bits; threads change none.
    again = stir.run(stir.Scene.from_toml(SCENE), threads=1)
    assert again.msd.d == m.d and np.array_equal(again.msd.msd, m.msd)


def test_quickstart_run_is_bitwise_the_cli_run(stir_bin, tmp_path):
    py_out, cli_out = tmp_path / "py", tmp_path / "cli"
    r = stir.run(stir.quickstart(), out=py_out)
    cli(stir_bin, "run", "--out", str(cli_out), "--quiet")
    for name in ("msd.csv", "scene.toml", "msd.svg"):
        assert (py_out / name).read_bytes() == (cli_out / name).read_bytes(), name
    for name in ("summary.csv", "drr.csv"):
        [a] = csv_rows((cli_out / name).read_text())
        [b] = csv_rows((py_out / name).read_text())
        same_but_wall(a, b)
    [summary] = csv_rows((cli_out / "summary.csv").read_text())
    assert float(summary["d"]) == r.msd.d
    assert float(summary["d_stderr"]) == r.msd.d_stderr
    [drr] = csv_rows((cli_out / "drr.csv").read_text())
    assert float(drr["ratio"]) == r.drr.ratio
    assert (py_out / "manifest.toml").is_file()


def test_run_refuses_too_much_work():
    big = {**TINY, "measure": {"msd": {"duration": 1e9, "realizations": 1000}}}
    with pytest.raises(stir.TooMuchWork):
        stir.run(stir.Scene.from_dict(big))
