import re
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"


def _missing_requirements():
    """The distributions of pyproject.toml's dependencies and test extra this interpreter lacks."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    missing = []
    for requirement in project["dependencies"] + project["optional-dependencies"]["test"]:
        name = re.match(r"[A-Za-z0-9._-]+", requirement).group()
        try:
            metadata.version(name)
        except metadata.PackageNotFoundError:
            missing.append(name)
    return missing


def pytest_configure(config):
    """One clear line, before collection, instead of an import error for every module (doctests included)."""
    if missing := _missing_requirements():
        pytest.exit(f"{sys.executable} lacks dispersion's requirements {', '.join(missing)}: install as README.md "
                    f"says (python3 -m venv .venv && .venv/bin/pip install -e '.[test]') and run .venv/bin/python "
                    f"-m pytest", returncode=pytest.ExitCode.USAGE_ERROR)


def _scenario(name):
    from dispersion.scenario import read_scenario     # here, not at import: after pytest_configure's check
    return read_scenario(SCENARIOS / name)


@pytest.fixture(scope="session")
def maxq():
    """Tables 1-3 of the monograph (scenarios/seed_rigid_maxq.toml)."""
    return _scenario("seed_rigid_maxq.toml")


@pytest.fixture(scope="session")
def liftoff():
    """Tables 5-6, eqs 146 and 148 (scenarios/seed_bending_liftoff.toml)."""
    return _scenario("seed_bending_liftoff.toml")


@pytest.fixture(scope="session")
def staging():
    """Table 7 (scenarios/seed_slosh_staging.toml)."""
    return _scenario("seed_slosh_staging.toml")


@pytest.fixture(scope="session")
def atlas():
    """The illustrative Atlas/Centaur booster-phase ascent (scenarios/atlas_centaur_ascent.toml)."""
    return _scenario("atlas_centaur_ascent.toml")


#: examples per property-based test: a bounded number by default, ten times as many under ``slow``
FUZZ_EXAMPLES, FUZZ_EXAMPLES_SLOW = 25, 250


@pytest.fixture(params=[pytest.param(FUZZ_EXAMPLES, id="bounded"),
                        pytest.param(FUZZ_EXAMPLES_SLOW, id="thorough", marks=pytest.mark.slow)])
def fuzz(request):
    """``fuzz(prop, *strategies)`` runs the hypothesis property ``prop`` with this test's budget of
    examples, derandomized (the same examples every run, so CI cannot flake) and with no example
    database written into the clone."""
    from hypothesis import HealthCheck, given, settings

    def run(prop, *strategies):
        settings(max_examples=request.param, deadline=None, database=None, derandomize=True,
                 suppress_health_check=list(HealthCheck))(given(*strategies)(prop))()
    return run
