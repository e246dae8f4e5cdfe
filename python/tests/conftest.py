"""Shared fixtures: the CLI binary (built by `cargo test` or `cargo build`) and
a small collected dataset written by it."""

import csv
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def cli_path() -> Path:
    path = Path(os.environ.get("TENDON_IK_CLI", ROOT / "target" / "debug" / "tendon-ik"))
    assert path.exists(), f"the CLI {path} is missing: build it with `cargo build` (or set TENDON_IK_CLI)"
    return path


@pytest.fixture(scope="session")
def cli():
    exe = cli_path()

    def run(*args, check=True):
        r = subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True)
        if check and r.returncode != 0:
            raise AssertionError(f"tendon-ik {' '.join(map(str, args))} failed:\n{r.stderr}")
        return r

    return run


def read_csv(path):
    """A CSV as a dict of float64 arrays per column; the CLI writes shortest
    round-trip decimals, so `float` gives back the exact bits."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    return {name: np.array([float(r[j]) for r in body]) for j, name in enumerate(header)}


@pytest.fixture(scope="session")
def data_csv(cli, tmp_path_factory):
    path = tmp_path_factory.mktemp("data") / "data.csv"
    cli("collect", "--out", path, "--samples", 1500, "--seed", 3)
    return path


@pytest.fixture(scope="session")
def data(data_csv):
    return read_csv(data_csv)


@pytest.fixture(scope="session")
def xy(data):
    X = np.column_stack([data[c] for c in ("x_mm", "y_mm", "z_mm")])
    Y = np.column_stack([data[c] for c in ("right", "left")])
    return X, Y
