"""Suite-wide policy: only tests marked ``dds`` get one rerun of a failure.

``dds`` marks the tests whose outcome depends on DDS discovery or on a subprocess being
scheduled in time on a shared 2-core machine (tests/ros, ``play``, the killed run and sweep).
Every other test, numerical ones above all, fails on its first failure.
"""

import pytest

RERUN = pytest.mark.flaky(reruns=1, reruns_delay=2)  # pytest-rerunfailures


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.get_closest_marker("dds") is not None:
            item.add_marker(RERUN)
