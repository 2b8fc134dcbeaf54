"""Shared fixtures of the core tests: the worked examples of the mold model."""

import pytest

from StackMold.core import instances


@pytest.fixture
def four_layer():
    """e0 = A1 | e1 = A2, e2 = B2 | e3 = A3, e4 = B3 | e5 = A4."""
    return instances.four_layer_ab()


@pytest.fixture
def figurine():
    """Feet e0 (A), e1 (B); body e2/e3, e4/e5; neck e6/e7; head e8/e9, e10/e11."""
    return instances.figurine_layers()
