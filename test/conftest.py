"""Shared fixtures and tolerance helpers."""

from __future__ import annotations

import numpy as np
import pytest


def assert_close(actual, expected, atol: float, what: str = "") -> None:
    actual, expected = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    err = float(np.max(np.abs(actual - expected))) if actual.size else 0.0
    assert actual.shape == expected.shape, f"{what}: shape {actual.shape} != {expected.shape}"
    assert err <= atol, f"{what}: max abs error {err:.3e} > {atol:.1e}"


@pytest.fixture(scope="session")
def body():
    from affordance_predictor.body import HumanBody

    return HumanBody.from_urdf()


@pytest.fixture(scope="session")
def scene():
    from affordance_predictor.scene import load_scene

    return load_scene()


@pytest.fixture
def rng():
    return np.random.default_rng(1234)
