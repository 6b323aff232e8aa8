import numpy as np
import pytest

import crossing
from crossing.path import LinePath


@pytest.fixture(scope="session")
def five_bar_problem():
    return crossing.load_problem("five_bar_thesis")


@pytest.fixture(scope="session")
def five_bar(five_bar_problem):
    return crossing.build_mechanism(five_bar_problem)


@pytest.fixture(scope="session")
def thesis_solution(five_bar_problem):
    return crossing.plan(five_bar_problem, "polynomial")


@pytest.fixture(scope="session")
def quintic_solution(five_bar_problem):
    return crossing.plan(five_bar_problem, "quintic")


@pytest.fixture(scope="session")
def exact_line():
    """The thesis line shifted to pass through the exact singular point (0, sqrt(0.06))."""
    ys = np.sqrt(0.06)
    return LinePath(np.array([0.1, ys + 0.1]), np.array([-0.1, ys - 0.1]))
