"""Fixtures: an iceoryx2 domain of the test's own (see `support.Domain`), removed afterwards."""

import pytest

from support import Domain


@pytest.fixture
def domain():
    d = Domain()
    try:
        yield d
    finally:
        d.remove()
