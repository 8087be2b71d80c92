"""Shared fixtures: the default model, compiled once per session."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import strategies as st

import fivelink as fl
from fivelink.spec import JOINT_NAMES


@pytest.fixture(scope="session")
def skeleton():
    return fl.load_skeleton()


@pytest.fixture(scope="session")
def thumb(skeleton):
    return fl.build_thumb_model(skeleton)


@pytest.fixture(scope="session")
def tendons():
    return fl.load_tendons()


@pytest.fixture(scope="session")
def paths(thumb, tendons):
    return fl.compile_paths(thumb, tendons)


@pytest.fixture(scope="session")
def task_postures(skeleton):
    return {name: fl.load_posture(name, skeleton=skeleton) for name in fl.available("postures")}


def postures_in_range(skel):
    """Hypothesis strategy: joint-angle vectors [rad] inside the ranges of ``skel``."""
    lo, hi = skel.lower, skel.upper
    return st.tuples(
        *(st.floats(float(a), float(b), allow_nan=False) for a, b in zip(lo, hi, strict=True))
    ).map(np.array)


def random_q(skel, rng, n):
    return rng.uniform(skel.lower, skel.upper, size=(n, len(JOINT_NAMES)))


@pytest.fixture(scope="session")
def sph_skeleton():
    return fl.load_skeleton("spherical-cmc")


@pytest.fixture(scope="session")
def sph_thumb(sph_skeleton):
    return fl.build_thumb_model(sph_skeleton)


@pytest.fixture(scope="session")
def sph_paths(sph_thumb, tendons):
    return fl.compile_paths(sph_thumb, tendons)
