"""The soft-tissue pieces the carpus model adds, against closed forms: per-face Blankevoort
contact, the wrapped minimum-length path over a cylinder, the fibre forces' balance, mass
properties, STL round trip."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fivelink.tissue import ContactSurface, TriMesh, contact_wrench, linear_law
from fivelink.tissue.contact import ActiveSurface
from fivelink.tissue.mesh import mass_properties, read_stl, write_stl
from fivelink.tissue.wrap import Placed, ViaPath, fibre_forces, shortest_path

from .test_tissue import _plate


class _Cylinder:
    """The exact signed distance of an infinite cylinder along z (radius r [m])."""

    def __init__(self, r: float) -> None:
        self.r = r

    def at(self, p: np.ndarray):
        rho = np.hypot(p[:, 0], p[:, 1])
        g = np.zeros_like(p)
        g[:, 0], g[:, 1] = p[:, 0] / rho, p[:, 1] / rho
        return rho - self.r, g


def test_blankevoort_with_a_thickness_per_face():
    s, u = 4e6, 0.05e-3
    passive = ContactSurface(_plate(30, 20e-3, 0.0, up=True))
    mesh = _plate(8, 5e-3, 0.0, up=False)
    t = np.where(np.arange(len(mesh.faces)) % 2 == 0, 1e-3, 2e-3)  # two layers' thickness per face
    active = ActiveSurface.of(mesh, t)
    res = contact_wrench(
        active, np.eye(3), np.array([0, 0, -u]), passive, linear_law(s), np.zeros(3)
    )
    expected = (s * u / t * mesh.areas).sum()
    assert res.force[2] == pytest.approx(expected, rel=1e-9)
    with pytest.raises(ValueError, match="thickness"):
        contact_wrench(mesh, np.eye(3), np.array([0, 0, -u]), passive, linear_law(s), np.zeros(3))


@pytest.mark.parametrize("rise", [0.0, 6e-3])
def test_wrapped_path_over_a_cylinder_is_tangents_plus_arc(rise):
    r, c, d = 5e-3, 0.2e-3, 12e-3
    a = np.array([-d * math.cos(0.3), d * math.sin(0.3), 0.0])
    b = np.array([d * math.cos(0.3), d * math.sin(0.3), rise])
    bone = Placed(_Cylinder(r), np.eye(3), np.zeros(3))  # type: ignore[arg-type]
    path = shortest_path(a, b, [bone], clearance=c, max_segment=0.25e-3, tol=1e-10, max_iter=20000)
    re = r + c
    tangent = math.sqrt(d**2 - re**2)
    angle = (math.pi - 0.6) - 2 * math.acos(re / d)  # the arc over the near side (y > 0)
    planar = 2 * tangent + re * angle
    expected = math.hypot(planar, rise)  # unrolled onto a plane: a straight line
    assert path.length == pytest.approx(expected, rel=2e-3)
    assert (path.contact >= 0).sum() >= 3
    assert path.nodes[:, 1].max() == pytest.approx(re, abs=0.05e-3)  # over the top of the cylinder
    d_all, _ = bone.at(path.nodes[1:-1])
    assert d_all.min() >= c * 0.99  # never inside the bone


def test_fibre_forces_balance_and_pull_along_the_path():
    nodes = np.array([[0, 0, 0], [1, 1, 0], [2, 1.5, 0], [3, 0, 0]], float) * 1e-3
    f = fibre_forces(nodes, 2.0)
    np.testing.assert_allclose(f.sum(axis=0), 0.0, atol=1e-12)  # the fibre is in equilibrium
    e0 = (nodes[1] - nodes[0]) / np.linalg.norm(nodes[1] - nodes[0])
    np.testing.assert_allclose(f[0], 2.0 * e0, rtol=1e-12)  # eq. 5 at an insertion
    via = ViaPath(nodes, np.array([0, 1, 1, 2]), np.zeros(4, dtype=int))
    np.testing.assert_allclose(via.forces(nodes, np.array([2.0])), f, rtol=1e-12)
    seg = np.linalg.norm(np.diff(nodes, axis=0), axis=1).sum()
    assert via.lengths(nodes, 1)[0] == pytest.approx(seg, rel=1e-12)


def test_straight_fibre_clear_of_the_bone_stays_straight():
    bone = Placed(_Cylinder(2e-3), np.eye(3), np.zeros(3))  # type: ignore[arg-type]
    a, b = np.array([-5e-3, 6e-3, 0]), np.array([5e-3, 6e-3, 1e-3])
    path = shortest_path(a, b, [bone])
    assert path.length == pytest.approx(np.linalg.norm(b - a), rel=1e-9)
    assert (path.contact < 0).all()


def _box(lo, hi) -> TriMesh:
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    v = np.array(
        [
            [x0, y0, z0],
            [x1, y0, z0],
            [x1, y1, z0],
            [x0, y1, z0],
            [x0, y0, z1],
            [x1, y0, z1],
            [x1, y1, z1],
            [x0, y1, z1],
        ]
    )
    f = np.array(
        [
            [0, 2, 1],
            [0, 3, 2],
            [4, 5, 6],
            [4, 6, 7],
            [0, 1, 5],
            [0, 5, 4],
            [1, 2, 6],
            [1, 6, 5],
            [2, 3, 7],
            [2, 7, 6],
            [3, 0, 4],
            [3, 4, 7],
        ]
    )
    return TriMesh(v, f)


def test_mass_properties_of_a_box():
    m = _box((1.0, 2.0, 3.0), (3.0, 3.0, 6.0))  # 2 x 1 x 3
    com, inertia = mass_properties(m, 12.0)
    np.testing.assert_allclose(com, [2.0, 2.5, 4.5], rtol=1e-12)
    np.testing.assert_allclose(
        np.diag(inertia), [12 * (1 + 9) / 12, 12 * (4 + 9) / 12, 12 * (4 + 1) / 12], rtol=1e-12
    )
    np.testing.assert_allclose(inertia - np.diag(np.diag(inertia)), 0.0, atol=1e-12)


def test_stl_round_trip(tmp_path):
    m = _box((0.0, 0.0, 0.0), (2e-3, 1e-3, 3e-3))
    write_stl(tmp_path / "box.stl", m, scale=1e3)
    back = read_stl(tmp_path / "box.stl", scale=1e-3)
    assert len(back.faces) == 12 and len(back.vertices) == 8
    assert mass_properties(back, 1.0)[0] == pytest.approx([1e-3, 0.5e-3, 1.5e-3], rel=1e-6)
    (tmp_path / "bad.stl").write_text("solid nothing\nendsolid\n")
    with pytest.raises(ValueError, match="not an STL"):
        read_stl(tmp_path / "bad.stl")
