"""Shared fixtures: simulated recordings of the repository's scenarios."""

import pathlib

import numpy as np
import pytest

import radar_registration as rr

ROOT = pathlib.Path(__file__).resolve().parents[3]
SCENARIOS = ROOT / "scenarios"


def load_csv(path):
    """A CSV file written by `radar-registration simulate` as a float64 array."""
    return np.atleast_2d(np.loadtxt(path, delimiter=",", skiprows=1))


def load_toml(path):
    try:
        import tomllib
    except ImportError:  # Python < 3.11
        tomli = pytest.importorskip("tomli")
        return tomli.loads(pathlib.Path(path).read_text())
    return tomllib.loads(pathlib.Path(path).read_text())


@pytest.fixture(scope="session")
def paper():
    return SCENARIOS / "paper-2013.toml"


@pytest.fixture(scope="session")
def recording(tmp_path_factory, paper):
    """A recording of the paper's scenario written by `simulate` (seed 7) and read back."""
    d = tmp_path_factory.mktemp("paper")
    sim = rr.simulate(paper, seed=7, out=d / "rec")
    return d / "rec", sim
