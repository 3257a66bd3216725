"""Shared test options: ``--full`` runs the long physics runs marked ``slow``."""
import pytest


def pytest_addoption(parser):
    parser.addoption("--full", action="store_true", default=False,
                     help="also run the long physics runs (marked slow)")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--full"):
        return
    skip = pytest.mark.skip(reason="long physics run: use --full")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)
