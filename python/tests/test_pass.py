"""stir.straight_pass: the CLI's `stir pass`, bit for bit, and the Darwin drift volume."""

import math

import numpy as np
import pytest

import stir
from conftest import cli, same_but_wall


def tables(text: str):
    """The CSV tables of `stir pass --csv` (pass rows, then the drift row), as lists of dicts
    (a new header line starts a table)."""
    out = []
    header = None
    for line in text.splitlines():
        cells = line.split(",")
        if cells[0] in ("beta", "drift_volume"):
            header = cells
            out.append([])
        else:
            out[-1].append(dict(zip(header, cells)))
    return out


@pytest.mark.parametrize(
    "kw, flags",
    [
        (dict(beta=2, rho=[0.0, 0.5, 1, 2, 5]), ["--beta", "2", "--rho", "0,0.5,1,2,5"]),
        (dict(beta=-1.5, rho=0.7, length=200, radius=1.5, speed=2, tolerance=1e-10),
         ["--beta=-1.5", "--rho", "0.7", "--length", "200", "--radius", "1.5",
          "--speed", "2", "--tolerance", "1e-10"]),
        (dict(beta=1, rho=[1, 3], drift=True, rho_max=10, length=300),
         ["--beta", "1", "--rho", "1,3", "--drift", "--rho-max", "10", "--length", "300"]),
        (dict(beta=-2, drift=True), ["--beta=-2", "--drift"]),
    ],
)
def test_bitwise_equal_to_the_cli(stir_bin, kw, flags):
    r = stir.straight_pass(**kw)
    ours, theirs = tables(r.csv), tables(cli(stir_bin, "pass", *flags, "--csv"))
    assert len(ours) == len(theirs) == bool(kw.get("rho") is not None) + bool(kw.get("drift"))
    for a, b in zip(theirs, ours):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            same_but_wall(x, y)
    # And the attributes are those numbers.
    if kw.get("rho") is not None:
        rows = theirs[0]
        assert isinstance(r.dz, np.ndarray) and r.dz.shape == (len(rows),)
        assert [float(x["dz"]) for x in rows] == r.dz.tolist()
        assert [float(x["drho"]) for x in rows] == r.drho.tolist()
        assert [float(x["rho"]) for x in rows] == r.rho.tolist()
        assert [int(x["steps"]) for x in rows] == r.steps.tolist()
        assert r.complete.all() and r.body_contacts.sum() == 0
    else:
        assert r.dz.shape == (0,)
    if kw.get("drift"):
        [d] = theirs[-1]
        assert float(d["drift_volume"]) == r.drift.drift_volume
        assert float(d["entrainment"]) == r.drift.entrainment
        assert r.drift.converged and r.drift.passes > 0
    else:
        assert r.drift is None


def test_darwin_drift_volume_is_two_thirds_pi():
    # β = 0 (a neutral squirmer, a translating sphere): the Darwin drift volume 2πa³/3 of an
    # infinite path, less the two deficits of a finite one (src/kernel/near_field/drift.rs):
    # the tail beyond ρ_max (Δz ≈ C a⁶/ρ⁵ with C = 9π/64, from second-order theory) and the
    # source dipole's reflux over the path length S.
    s, rmax = 1000.0, 30.0
    d = stir.straight_pass(beta=0, drift=True, length=s, rho_max=rmax).drift
    tail = 2 * math.pi * (9 * math.pi / 64) / (3 * rmax**3)
    reflux = math.pi * (2 - s / math.sqrt(rmax**2 + 0.25 * s**2))
    assert d.converged and d.drift_volume_error < 1e-6
    assert d.drift_volume + tail + reflux == pytest.approx(2 * math.pi / 3, rel=1e-4)
    # Units: lengths in a, so a sphere of radius 2 has 8 times the volume.
    d2 = stir.straight_pass(beta=0, drift=True, length=2 * s, rho_max=2 * rmax, radius=2).drift
    assert d2.drift_volume == pytest.approx(d.drift_volume, rel=1e-5)


@pytest.mark.parametrize(
    "kw, text",
    [
        (dict(beta=2e6, rho=1), "beta = 2e6: must be a finite number with |beta| ≤ 1e6"),
        (dict(rho=[1, -1]), "rho = -1: must be a finite number ≥ 0"),
        (dict(rho=1, length=0), "length = 0: must be a finite number > 0"),
        (dict(rho=1, radius=math.inf), "radius = inf: must be a finite number > 0"),
        (dict(rho=1, tolerance=1), "tolerance = 1: must be a relative tolerance in"),
        (dict(drift=True, rho_max=-3), "rho_max = -3: must be a finite number > 0"),
        (dict(beta=1), "rho = (none): give impact parameters"),
        (dict(rho="one"), "rho = 'one': must be a number or a sequence of numbers"),
    ],
)
def test_bad_input_names_the_keyword(kw, text):
    with pytest.raises(stir.SceneError) as e:
        stir.straight_pass(**kw)
    assert str(e.value).startswith("stir.straight_pass(): "), str(e.value)
    assert text in str(e.value), str(e.value)


def test_the_cli_rejects_the_same(stir_bin):
    import subprocess

    r = subprocess.run([str(stir_bin), "pass", "--beta", "2e6", "--rho", "1"],
                       capture_output=True, text=True)
    assert r.returncode != 0
    assert "--beta = 2e6: must be a finite number with |beta| ≤ 1e6" in r.stderr
