"""The shared soft-tissue elements against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fivelink.tissue import (
    ContactSurface,
    TriMesh,
    contact_wrench,
    linear_law,
    log_law,
    quadratic_ligament,
)
from fivelink.tissue.contact import LOG_LAW_LENGTH


def _plate(n: int, size: float, z: float, up: bool) -> TriMesh:
    xs = np.linspace(-size / 2, size / 2, n + 1)
    v = np.array([[x, y, z] for y in xs for x in xs])
    faces = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            b, c, d = a + 1, a + n + 1, a + n + 2
            faces += [(a, b, d), (a, d, c)] if up else [(a, d, b), (a, c, d)]
    return TriMesh(v, np.array(faces))


@pytest.mark.parametrize("sampled", [False, True])
def test_flat_plate_pressed_to_a_known_depth(sampled):
    c, h, u = 1e9, 1e-3, 0.3e-3  # 1 N/mm^3, 1 mm, pressed 0.3 mm
    passive = ContactSurface(_plate(40, 20e-3, 0.0, up=True))  # normal +z
    active = _plate(10, 6e-3, 0.0, up=False)  # normal -z, facing the passive plate
    law = log_law(c, h)
    res = contact_wrench(
        active,
        np.eye(3),
        np.array([0.0, 0.0, -u]),
        passive,
        law,
        np.array([0.0, 0.0, -u]),
        sampled=sampled,
    )
    area = 6e-3**2
    expected = -c * LOG_LAW_LENGTH * area * math.log(1 - u / (2 * h))
    np.testing.assert_allclose(res.force, [0.0, 0.0, expected], rtol=1e-9, atol=1e-12)
    assert res.area == pytest.approx(area, rel=1e-12)
    # symmetric patch: no moment about its centroid
    np.testing.assert_allclose(res.moment, 0.0, atol=1e-12)
    # a plate held off the surface makes no force
    off = contact_wrench(active, np.eye(3), np.array([0.0, 0.0, 1e-4]), passive, law, np.zeros(3))
    assert np.all(off.force == 0.0)


def test_blankevoort_linear_law_between_parallel_plates():
    e, nu, t, u = 4e6, 0.45, 2e-3, 0.1e-3
    s = (1 - nu) * e / ((1 + nu) * (1 - 2 * nu))
    passive = ContactSurface(_plate(30, 20e-3, 0.0, up=True))
    active = _plate(8, 5e-3, 0.0, up=False)
    res = contact_wrench(
        active, np.eye(3), np.array([0, 0, -u]), passive, linear_law(s, t), np.zeros(3)
    )
    assert res.force[2] == pytest.approx(s * u / t * 25e-6, rel=1e-9)


def test_ligament_is_slack_then_quadratic():
    k, l0 = 7.5e6, 10e-3
    assert quadratic_ligament(9e-3, l0, k) == 0.0
    assert quadratic_ligament(l0, l0, k) == 0.0
    assert quadratic_ligament(11e-3, l0, k) == pytest.approx(7.5, rel=1e-12)  # 7.5 N/mm^2 x 1 mm^2
    assert quadratic_ligament(12e-3, l0, k) == pytest.approx(30.0, rel=1e-12)
