"""Shared test options: ``--full`` runs the long physics runs marked ``slow`` and the
property-based tests with the larger Hypothesis profile.

Hypothesis profiles: ``default`` runs each property with the example count its test
states (bounded, so the default run stays fast) and derandomized, so a CI failure is
reproducible; ``full`` multiplies the counts by 10 with fresh random examples.
"""
import pytest
from hypothesis import HealthCheck, settings

settings.register_profile("default", derandomize=True, deadline=None, database=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("full", deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("default")

#: multiplier of every property's example count (10 under --full)
EXAMPLES = {"scale": 1}


def pytest_addoption(parser):
    parser.addoption("--full", action="store_true", default=False,
                     help="also run the long physics runs (marked slow)")


def pytest_configure(config):
    if config.getoption("--full"):
        settings.load_profile("full")
        EXAMPLES["scale"] = 10


def pytest_collection_modifyitems(config, items):
    if config.getoption("--full"):
        return
    skip = pytest.mark.skip(reason="long physics run: use --full")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


def examples(n: int) -> int:
    """A property's example count: ``n`` by default, 10 n under --full."""
    return n * EXAMPLES["scale"]
