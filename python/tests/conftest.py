"""Shared helpers: the stir binary the Python results are compared with, bit for bit."""

import csv
import io
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def stir_bin() -> pathlib.Path:
    """The CLI built from this checkout (`cargo build --release`), or $STIR_BIN."""
    path = pathlib.Path(os.environ.get("STIR_BIN", ROOT / "target" / "release" / "stir"))
    if not path.is_file():
        pytest.fail(f"{path} is missing: build the CLI with `cargo build --release` first")
    return path


def cli(stir_bin, *args: str) -> str:
    """Run the binary and return its standard output."""
    r = subprocess.run([str(stir_bin), *args], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return r.stdout


def csv_rows(text: str):
    """CSV text as a list of dicts."""
    return list(csv.DictReader(io.StringIO(text)))


def same_but_wall(a: dict, b: dict) -> None:
    """Every column equal as text (the same bits: shortest round-trip floats) except the wall
    time."""
    assert a.keys() == b.keys()
    for k in a:
        if k != "wall_s" and k != "wall_s_total":
            assert a[k] == b[k], f"column {k}: {a[k]} != {b[k]}"
