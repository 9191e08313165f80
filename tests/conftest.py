"""Shared pytest fixtures and settings for the ltlswarm suite."""

from __future__ import annotations

import os

import pytest

# Never reach a model hub: the embedding model ships inside a PyPI package.
os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("TRANSFORMERS_OFFLINE", "1")


def pytest_asyncio_loop_factories(config, item):  # type: ignore[no-untyped-def]
    """Tests marked `virtual_time` run on the lockstep loop (actors.runtime.timebase): their
    sleeps and timers cost no wall time and their event order does not depend on load."""
    import asyncio

    if item.get_closest_marker("virtual_time") is None:
        return {"asyncio": asyncio.new_event_loop}
    from ltlswarm.actors.runtime.timebase import VirtualTimeLoop

    return {"virtual": VirtualTimeLoop}


@pytest.hookimpl(tryfirst=True)  # before xdist reads the groups
def pytest_collection_modifyitems(config, items):  # type: ignore[no-untyped-def]
    """With pytest-xdist (`tools/test.sh` runs `-n 2 --dist loadgroup`), the end-to-end tests
    (`slow`) and the real-time protocol tests (`wall_clock`) share one worker and so run one
    after another: an end-to-end test starts tens of processes on the wall clock, and a
    MAVLink test beside it would wait for its acknowledgements on a starved CPU. The other
    worker takes the rest, whose outcome does not depend on the load."""
    for item in items:
        if item.get_closest_marker("slow") or item.get_closest_marker("wall_clock"):
            item.add_marker(pytest.mark.xdist_group("wall_clock"))
