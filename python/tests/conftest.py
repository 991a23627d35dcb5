"""Fixtures: an iceoryx2 domain of the test's own (see `support.Domain`), removed afterwards."""

import pytest

from support import Domain


@pytest.fixture
def domain():
    d = Domain()
    try:
        yield d
    finally:
        # A test that failed half-way may leave its processes running: end them first.
        from cosim import stop_all

        stop_all()
        d.remove()
