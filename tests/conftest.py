"""Shared helpers of the fmpy test suite: where the packaged FMUs are, and an independent model of the
plant (numpy/scipy, written from the paper, not from the Rust code)."""

import functools
import pathlib
import subprocess

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
DIST = ROOT / "dist"
PLANT_FMU = DIST / "GyroscopePlant.fmu"
CONTROLLER_FMU = DIST / "FosmcStcController.fmu"

# Section V of the paper.
PAPER = dict(m=1.8e-7, k_xx=63.955, k_yy=95.92, k_xy=12.779, d_xx=1.8e-6, d_yy=1.8e-6, d_xy=3.6e-7,
             omega_0=1000.0)


@functools.cache
def catalog():
    """The model identifiers of the workspace's FMUs, from the one list (packaging's CATALOG)."""
    lister = ROOT / "target" / "release" / "package-fmus"
    if not lister.exists():
        pytest.fail(f"{lister} is missing: run `cargo build --release -p packaging` first")
    lines = subprocess.run([str(lister), "--list"], check=True, capture_output=True, text=True).stdout.splitlines()
    return tuple(line.split()[0] for line in lines)


def require(path):
    if not path.exists():
        pytest.fail(f"{path} is missing: run `cargo run --release -p packaging` first (tests/run_all.sh does)")
    return str(path)


@pytest.fixture(scope="session")
def plant_fmu():
    return require(PLANT_FMU)


@pytest.fixture(scope="session")
def controller_fmu():
    return require(CONTROLLER_FMU)


def plant_matrices(omega_z, p=PAPER):
    """z = [x, y, v_x, v_y]; z' = A z + B (u + E), eqs. (3)-(10)."""
    s = p["m"] * p["omega_0"] ** 2
    d = p["m"] * p["omega_0"]
    K = np.array([[p["k_xx"] / s, p["k_xy"] / s], [p["k_xy"] / s, p["k_yy"] / s]])
    D = np.array([[p["d_xx"] / d, p["d_xy"] / d], [p["d_xy"] / d, p["d_yy"] / d]])
    Omega = np.array([[0.0, -omega_z], [omega_z, 0.0]])
    A = np.zeros((4, 4))
    A[0:2, 2:4] = np.eye(2)
    A[2:4, 0:2] = -K
    A[2:4, 2:4] = -(D + 2.0 * Omega)
    B = np.zeros((4, 2))
    B[2:4, :] = np.eye(2)
    return A, B
