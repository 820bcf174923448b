"""Shared test settings and fixtures: the paper's law, chamber, tube, fluid and chains.

The objects themselves live in :mod:`testkit.paper` (importable from any test module for
module-level use, e.g. in ``parametrize``); the fixtures hand out the same objects.
"""

import logging
import os

import matplotlib
import pytest
from hypothesis import HealthCheck, settings

from testkit import paper

matplotlib.use("Agg")

# The suite tests numba's kernels: no ahead-of-time module a build left in the user's cache is
# loaded, and none is built in the background (tests/integrate/test_aot.py builds its own).
os.environ["OGDENFIT_AOT"] = "0"

settings.register_profile(
    "ogdenfit", max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ogdenfit"))


@pytest.fixture(autouse=True)
def _restore_log_levels():
    """The CLI run in-process sets the root and ``ogdenfit`` loggers' levels (``-q``, ``-v``);
    put them back after each test so that a later test's ``caplog`` sees what it logs."""
    loggers = [logging.getLogger(), logging.getLogger("ogdenfit")]
    levels = [lg.level for lg in loggers]
    yield
    for lg, level in zip(loggers, levels, strict=True):
        lg.setLevel(level)


@pytest.fixture
def paper_law():
    """The paper's three-term Ogden law."""
    return paper.PAPER_LAW


@pytest.fixture
def paper_chamber():
    """A paper chamber: r0 = 10 mm, d0 = 0.3 mm, c = 0."""
    return paper.PAPER_CHAMBER


@pytest.fixture
def glycerol():
    """The paper's fluid: glycerol, 1.2 Pa s, 1260 kg/m^3."""
    return paper.GLYCEROL


@pytest.fixture
def paper_tube():
    """The paper's tube: 0.4 m long, 1.5 mm radius."""
    return paper.TUBE


@pytest.fixture
def paper_chain():
    """``paper_chain(n, ...)``: n identical paper chambers (:func:`testkit.paper.paper_chain`)."""
    return paper.paper_chain
