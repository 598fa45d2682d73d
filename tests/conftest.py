from pathlib import Path

import pytest

from dispersion.scenario import read_scenario

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"


@pytest.fixture(scope="session")
def maxq():
    """Tables 1-3 of the monograph (scenarios/seed_rigid_maxq.toml)."""
    return read_scenario(SCENARIOS / "seed_rigid_maxq.toml")


@pytest.fixture(scope="session")
def liftoff():
    """Tables 5-6, eqs 146 and 148 (scenarios/seed_bending_liftoff.toml)."""
    return read_scenario(SCENARIOS / "seed_bending_liftoff.toml")


@pytest.fixture(scope="session")
def staging():
    """Table 7 (scenarios/seed_slosh_staging.toml)."""
    return read_scenario(SCENARIOS / "seed_slosh_staging.toml")


@pytest.fixture(scope="session")
def atlas():
    """The illustrative Atlas/Centaur booster-phase ascent (scenarios/atlas_centaur_ascent.toml)."""
    return read_scenario(SCENARIOS / "atlas_centaur_ascent.toml")
