"""Block W, the wrapping cylinder: closed forms, continuity at lift-off, both moment-arm
methods, validity margins, and the file format."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

import fivelink as fl
from fivelink import blocks
from fivelink.exceptions import DataFileError, InvalidValue, PathGeometryError
from fivelink.spec import Block, ControlPoint, Tendon, check_tendon

Z = np.array([0.0, 0.0, 1.0])
ORIGIN = np.zeros(3)


def _w(p0, p1, c0=ORIGIN, c1=Z, r=1.0):
    syms = [ca.SX.sym(f"x{i}", 3) for i in range(4)]
    length, margin = blocks.length_w(*syms, r)
    grad = ca.gradient(length, ca.vertcat(*syms))
    f = ca.Function("f", syms, [length, margin, grad])
    out = f(*[np.asarray(a, dtype=float) for a in (p0, p1, c0, c1)])
    return float(out[0]), float(out[1]), np.asarray(out[2]).ravel()


def test_quarter_turn_with_rise_is_the_unrolled_straight_line():
    # tangent at (r, 0) coming from -y, tangent at (0, r) leaving toward -x: a quarter turn
    r, t1, t2, rise = 2.0, 3.0, 4.0, 1.5
    length, margin, _ = _w([r, -t1, 0.0], [-t2, r, rise], r=r)
    assert length == pytest.approx(math.hypot(t1 + t2 + r * math.pi / 2, rise), abs=1e-12)
    assert margin > 0


def test_half_plane_belt_over_a_pulley():
    # both ends hang at distance d from the axis, symmetric: planar closed form
    r, d = 1.5, 5.0
    length, _, _ = _w([d, -1e-9, 0.0], [-d, -1e-9, 0.0], c0=ORIGIN, c1=Z, r=r)
    alpha = math.acos(r / d)
    assert length == pytest.approx(
        2 * math.sqrt(d * d - r * r) + r * (math.pi - 2 * alpha), rel=1e-8
    )


def test_straight_when_the_line_clears_the_cylinder_and_other_side_by_swapping_the_axis():
    p0, p1 = np.array([3.0, 2.0, 0.0]), np.array([-3.0, 2.5, 1.0])
    straight = float(np.linalg.norm(p1 - p0))
    # right-handed about +z: the line passes 2.2 (> r) above the axis, on that side: clear
    length, _, _ = _w(p0, p1, r=1.0)
    assert length == pytest.approx(straight, abs=1e-14)
    # about -z the tendon is held below the cylinder: it must wrap round it
    length_other, _, _ = _w(p0, p1, c0=Z, c1=ORIGIN, r=1.0)
    assert length_other > straight + 1.0


def test_continuous_in_value_and_slope_at_lift_off():
    # move the end so that the line passes from wrapping to clear of the cylinder
    p0 = np.array([4.0, -3.0, 0.0])
    r = 1.0

    def at(s):
        return _w(p0, [-4.0, s, 0.5], r=r)

    # find the lift-off by bisection on the wrap angle
    lo, hi = -3.0, 3.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if blocks.wrap_angle(p0, [-4.0, mid, 0.5], ORIGIN, Z, r) > 0:
            hi = mid
        else:
            lo = mid
    eps = 1e-7
    (la, _, ga), (lb, _, gb) = at(lo - eps), at(hi + eps)
    assert abs(la - lb) < 1e-6
    np.testing.assert_allclose(ga, gb, atol=1e-5)


@pytest.mark.parametrize("seed", range(5))
def test_gradient_equals_finite_differences(seed):
    rng = np.random.default_rng(seed)
    pts = [rng.uniform(-4, 4, 3) for _ in range(2)] + [rng.uniform(-0.3, 0.3, 3), Z + 0.1]
    pts[0][:2] += 2 * np.sign(pts[0][:2])
    pts[1][:2] += 2 * np.sign(pts[1][:2])
    length, margin, grad = _w(*pts, r=0.8)
    assert margin > 0
    np.testing.assert_allclose(grad, _fd_gradient(lambda *x: _w(*x, r=0.8)[0], pts), atol=1e-7)


def _fd_gradient(length, pts, h: float = 1e-6) -> list[float]:
    """Central differences of ``length(*pts)`` in every coordinate of every point."""
    fd = []
    for k in range(len(pts)):
        for i in range(3):
            up = [p.copy() for p in pts]
            dn = [p.copy() for p in pts]
            up[k][i] += h
            dn[k][i] -= h
            fd.append((length(*up) - length(*dn)) / (2 * h))
    return fd


def test_margins_flag_a_point_inside_and_a_wrap_past_150_degrees():
    _, inside, _ = _w([0.5, 0.0, 0.0], [-3.0, 1.0, 0.0], r=1.0)
    assert inside < 0
    # the end just clockwise of the start: the right-handed wrap goes nearly all the way round
    _, too_far, _ = _w([5.0, -3.0, 0.0], [5 * math.cos(-0.8), 5 * math.sin(-0.8), 0.0], r=1.0)
    assert too_far < 0
    _, ok, _ = _w([3.0, -3.0, 0.0], [-3.0, -3.0, 0.0], r=1.0)
    assert ok > 0


# ------------------------------------------------------------------ on the thumb model


def _coaxial_ip_tendon(thumb, radius=6e-3, offset=(0.0, 0.0)) -> Tendon:
    """A tendon wrapped volarly over a cylinder on P1 coaxial with the IP axis."""
    ip = thumb.skeleton.joint("ip_fe")
    a, u = ip.point, ip.direction
    volar = np.array([1.0, 0.0, 0.0])
    volar = volar - volar.dot(u) * u
    volar /= np.linalg.norm(volar)
    along = np.cross(u, volar)  # in the plane normal to the axis, 90 deg from volar
    c = a + offset[0] * volar + offset[1] * along
    pts = (
        ControlPoint("p1", "proximal_phalanx", a + 5.5e-3 * volar + 15e-3 * along, "test"),
        ControlPoint("c0", "proximal_phalanx", c - 5e-3 * u, "test"),
        ControlPoint("c1", "proximal_phalanx", c + 5e-3 * u, "test"),
        ControlPoint("p2", "distal_phalanx", a + 5.5e-3 * volar - 15e-3 * along, "test"),
    )
    # about -u the short way round (volar of the axis) is the right-handed one
    block = Block(kind="W", points=("p1", "p2"), axis=("c1", "c0"), radius=radius)
    t = Tendon(
        name="WRAP",
        pattern="W",
        points=pts,
        blocks=(block,),
        pcsa={s: 1e-4 for s in fl.spec.PCSA_SETS},
        pcsa_source={s: "test" for s in fl.spec.PCSA_SETS},
    )
    check_tendon(t)
    return t


def test_coaxial_cylinder_gives_its_radius_as_the_moment_arm_both_ways(thumb):
    t = _coaxial_ip_tendon(thumb)
    pm = fl.compile_paths(thumb, [t])
    wrapped = 0
    for ip in np.radians(np.arange(-40.0, 41.0, 10.0)):
        q = np.array([0.0, 0.0, 0.0, 0.0, ip])
        _, arms = fl.paths.lengths_and_moment_arms(pm, q, allow_out_of_range=True)
        geo = fl.paths.moment_arms_geometric(pm, q)
        np.testing.assert_allclose(arms, geo, atol=1e-9)  # 1e-6 mm
        np.testing.assert_allclose(arms[0, :4], 0.0, atol=1e-12)  # crosses the IP only
        p1, c0, c1, p2 = fl.paths.node_forces(pm, q)[0].points
        if blocks.wrap_angle(p1, p2, c1, c0, 6e-3) > 1e-9:
            wrapped += 1
            assert abs(arms[0, 4]) == pytest.approx(6e-3, abs=1e-12)
        else:
            assert abs(arms[0, 4]) > 6e-3  # the straight line clears the cylinder
    assert 3 <= wrapped <= 8


def test_offset_cylinder_both_methods_agree_at_random_postures(thumb, skeleton):
    t = _coaxial_ip_tendon(thumb, radius=4e-3, offset=(2e-3, 1e-3))
    pm = fl.compile_paths(thumb, [t])
    rng = np.random.default_rng(3)
    qs = rng.uniform(skeleton.lower, skeleton.upper, size=(40, 5))
    qs[:, 4] = rng.uniform(-0.2, 1.2, 40)
    _, arms = fl.paths.moment_arms_batch(pm, qs, allow_out_of_range=True)
    for q, a in zip(qs, arms, strict=True):
        np.testing.assert_allclose(a, fl.paths.moment_arms_geometric(pm, q), atol=1e-9)


def test_point_inside_the_cylinder_is_a_geometry_error(thumb):
    t = _coaxial_ip_tendon(thumb, radius=20e-3)
    pm = fl.compile_paths(thumb, [t])
    with pytest.raises(PathGeometryError, match="W"):
        fl.paths.lengths_and_moment_arms(pm, np.zeros(5))


def test_python_tendon_with_a_bad_cylinder_is_one_error(thumb):
    t = _coaxial_ip_tendon(thumb)
    b = t.blocks[0]
    for bad, msg in (
        (Block("W", b.points, axis=("c0", "c0"), radius=b.radius), "two different"),
        (Block("W", b.points, axis=("c0", "p2"), radius=b.radius), "one body"),
        (Block("W", b.points, axis=b.axis, radius=-1.0), "positive"),
    ):
        with pytest.raises(InvalidValue, match=msg):
            check_tendon(Tendon(t.name, "W", t.points, (bad,), t.pcsa, t.pcsa_source))


def test_tendon_file_with_a_wrap_block(tmp_path):
    text = (fl.resources.data_dir("tendons") / "APL.toml").read_text()
    text = text.replace('kind = "A"\npoints = ["first_compartment", "insertion"]', "")
    extra = """
[[points]]
name = "cyl_a"
body = "trapezium"
position_mm = [0.0, 20.0, 0.0]
source = "test"

[[points]]
name = "cyl_b"
body = "trapezium"
position_mm = [0.0, 20.0, 10.0]
source = "test"

[[blocks]]
kind = "W"
points = ["first_compartment", "insertion"]
axis = ["cyl_a", "cyl_b"]
radius_mm = 2.0
"""
    text = text.replace('pattern = "A"', 'pattern = "W"').replace("[[blocks]]\n\n", "") + extra
    (tmp_path / "APL.toml").write_text(text)
    t = fl.load_tendon(tmp_path / "APL.toml")
    assert t.blocks[-1].kind == "W" and t.blocks[-1].radius == pytest.approx(2e-3)
    (tmp_path / "APL.toml").write_text(
        text.replace('axis = ["cyl_a", "cyl_b"]', 'axis = ["cyl_a"]')
    )
    with pytest.raises(DataFileError, match="axis"):
        fl.load_tendon(tmp_path / "APL.toml")
    (tmp_path / "APL.toml").write_text(text.replace("radius_mm = 2.0", "radius_mm = 0.0"))
    with pytest.raises(DataFileError, match="radius_mm"):
        fl.load_tendon(tmp_path / "APL.toml")


# ------------------------------------------------------------------ block S, the sphere


def _s(p0, p1, c=ORIGIN, r=1.0):
    syms = [ca.SX.sym(f"x{i}", 3) for i in range(3)]
    length, margin = blocks.length_s(*syms, r)
    grad = ca.gradient(length, ca.vertcat(*syms))
    f = ca.Function("f", syms, [length, margin, grad])
    out = f(*[np.asarray(a, dtype=float) for a in (p0, p1, c)])
    return float(out[0]), float(out[1]), np.asarray(out[2]).ravel()


@pytest.mark.parametrize(
    ("p0", "p1"), [([3.0, -0.5, 0.0], [-2.5, -0.2, 0.0]), ([2.0, 1.5, 0.0], [-4.0, 0.5, 0.0])]
)
def test_sphere_equals_the_cylinder_in_the_plane_through_its_centre(p0, p1):
    # points in z = 0: the sphere's geodesic lies in that plane, the cylinder's about z too
    ls, ms, _ = _s(p0, p1, r=1.0)
    lw_up, _, _ = _w(p0, p1, r=1.0)
    lw_down, _, _ = _w(p0, p1, c0=Z, c1=ORIGIN, r=1.0)
    assert ms > 0
    assert ls == pytest.approx(min(lw_up, lw_down), abs=1e-12)  # the short way round


def test_sphere_straight_when_clear_and_margins():
    p0, p1 = np.array([3.0, 2.0, 0.5]), np.array([-3.0, 2.5, 0.5])
    length, margin, _ = _s(p0, p1, r=1.0)
    assert length == pytest.approx(float(np.linalg.norm(p1 - p0)), abs=1e-14) and margin > 0
    _, inside, _ = _s([0.5, 0.0, 0.0], [-3.0, 1.0, 0.0], r=1.0)
    assert inside < 0


@pytest.mark.parametrize("seed", range(4))
def test_sphere_gradient_equals_finite_differences(seed):
    rng = np.random.default_rng(10 + seed)
    pts = [rng.uniform(-4, 4, 3) for _ in range(2)] + [rng.uniform(-0.3, 0.3, 3)]
    pts[0] += 2 * np.sign(pts[0])
    pts[1] += 2 * np.sign(pts[1])
    _, margin, grad = _s(*pts, r=0.8)
    assert margin > 0
    np.testing.assert_allclose(grad, _fd_gradient(lambda *x: _s(*x, r=0.8)[0], pts), atol=1e-7)


def test_sphere_on_a_hinge_axis_gives_its_radius_as_the_moment_arm(thumb):
    ip = thumb.skeleton.joint("ip_fe")
    a, u = ip.point, ip.direction
    volar = np.array([1.0, 0.0, 0.0]) - u[0] * u
    volar /= np.linalg.norm(volar)
    along = np.cross(u, volar)
    pts = (
        ControlPoint("p1", "proximal_phalanx", a + 5.5e-3 * volar + 15e-3 * along, "test"),
        ControlPoint("c", "proximal_phalanx", a, "test"),
        ControlPoint("p2", "distal_phalanx", a + 5.5e-3 * volar - 15e-3 * along, "test"),
    )
    t = Tendon(
        name="SPH",
        pattern="S",
        points=pts,
        blocks=(Block(kind="S", points=("p1", "p2"), centre="c", radius=6e-3),),
        pcsa={s: 1e-4 for s in fl.spec.PCSA_SETS},
        pcsa_source={s: "test" for s in fl.spec.PCSA_SETS},
    )
    check_tendon(t)
    pm = fl.compile_paths(thumb, [t])
    wrapped = 0
    for ip_deg in np.arange(-30.0, 31.0, 10.0):
        q = np.array([0.0, 0.0, 0.0, 0.0, np.radians(ip_deg)])
        _, arms = fl.paths.lengths_and_moment_arms(pm, q, allow_out_of_range=True)
        np.testing.assert_allclose(arms, fl.paths.moment_arms_geometric(pm, q), atol=1e-9)
        p1, c, p2 = fl.paths.node_forces(pm, q)[0].points
        if blocks.wrap_angle_sphere(p1, p2, c, 6e-3) > 1e-9:
            wrapped += 1
            assert abs(arms[0, 4]) == pytest.approx(6e-3, abs=1e-12)
    assert wrapped >= 2


def test_sphere_sampler_lies_on_the_sphere_between_tangent_lines():
    p0, p1, c, r = np.array([3.0, -0.5, 0.2]), np.array([-2.5, -0.2, -0.1]), np.zeros(3), 1.0
    pts = blocks.sample_s(p0, p1, c, r)
    np.testing.assert_allclose(pts[0], p0)
    np.testing.assert_allclose(pts[-1], p1)
    np.testing.assert_allclose(np.linalg.norm(pts[1:-1] - c, axis=1), r, rtol=1e-12)
    polyline = np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()
    assert polyline == pytest.approx(_s(p0, p1, c, r)[0], rel=2e-3)  # chords of the arc


def test_tendon_file_with_a_sphere_block(tmp_path):
    text = (fl.resources.data_dir("tendons") / "APL.toml").read_text()
    text = text.replace('pattern = "A"', 'pattern = "S"').replace(
        'kind = "A"\npoints = ["first_compartment", "insertion"]',
        'kind = "S"\npoints = ["first_compartment", "insertion"]\ncentre = "ball"\nradius_mm = 3.0',
    )
    text += '\n[[points]]\nname = "ball"\nbody = "trapezium"\nposition_mm = [0.0, 20.0, 0.0]\nsource = "test"\n'
    (tmp_path / "APL.toml").write_text(text)
    t = fl.load_tendon(tmp_path / "APL.toml")
    assert t.blocks[0].kind == "S" and t.blocks[0].centre == "ball"
    (tmp_path / "APL.toml").write_text(text.replace('centre = "ball"', 'centre = "nowhere"'))
    with pytest.raises(DataFileError, match="centre"):
        fl.load_tendon(tmp_path / "APL.toml")
