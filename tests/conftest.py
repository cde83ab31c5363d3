"""Shared fixtures."""

import pytest

from auv_gym import ODIN


@pytest.fixture
def odin():
    return ODIN
