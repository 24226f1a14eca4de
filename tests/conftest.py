import numpy as np
import pytest

import exohand as eh


@pytest.fixture(scope="session")
def hand() -> eh.Hand:
    return eh.Hand.default()


@pytest.fixture(scope="session")
def index(hand) -> eh.Finger:
    return hand.finger("index")


@pytest.fixture(scope="session")
def thumb(hand) -> eh.Finger:
    return hand.finger("thumb")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)
