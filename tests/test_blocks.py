"""The building blocks' geometry: Landsmeer III, the 1.3-chord arc, the C1 quartic."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from fivelink import blocks


def _eval(fn, *arrays):
    syms = [ca.SX.sym(f"x{i}", 3) for i in range(len(arrays))]
    length, margin = fn(*syms)
    f = ca.Function("f", syms, [length, margin])
    out = f(*[np.asarray(a, dtype=float) for a in arrays])
    return float(out[0]), float(out[1])


def _landsmeer_points(d, y, theta, lever=10.0, lift=0.0):
    """Symmetric planar case: joint at the origin, axis +z, proximal bone along -x, distal
    bone turned by theta; tendon offset y on the inside of the turn; sheath ends at d."""
    t2 = np.array([math.cos(theta), math.sin(theta), 0.0])
    n2 = np.array([-math.sin(theta), math.cos(theta), 0.0])
    s1 = np.array([-d, y, 0.0])
    before = s1 - lever * np.array([1.0, 0.0, 0.0])
    s2 = d * t2 + y * n2 + np.array([0.0, 0.0, lift])
    after = s2 + lever * t2
    return before, s1, s2, after, np.zeros(3), np.array([0.0, 0.0, 1.0])


@pytest.mark.parametrize("theta", [-0.6, -0.1, 0.0, 1e-6, 0.05, 0.4, 0.9, 1.4])
def test_b_is_landsmeer_iii_in_the_symmetric_case(theta):
    d, y = 9.0, 4.0
    length, margin = _eval(blocks.length_b, *_landsmeer_points(d, y, theta))
    expected = 2 * d if theta == 0.0 else d * theta / math.tan(theta / 2) - y * theta
    assert length == pytest.approx(expected, abs=1e-12)
    assert margin > 0


def test_b_shortening_and_growing_moment_arm():
    d, y, h = 9.0, 4.0, 1e-6
    thetas = np.linspace(0.0, 1.4, 15)

    def length(t):
        return _eval(blocks.length_b, *_landsmeer_points(d, y, t))[0]

    arms = [-(length(t + h) - length(t - h)) / (2 * h) for t in thetas]
    closed = [y] + [
        y - d / math.tan(t / 2) + d * t / (2 * math.sin(t / 2) ** 2) for t in thetas[1:]
    ]
    np.testing.assert_allclose(arms, closed, atol=1e-6)
    assert np.all(np.diff(arms) > 0)  # the moment arm grows with flexion
    assert arms[0] == pytest.approx(y, abs=1e-6)
    shortening = 2 * d - length(0.8)
    assert shortening == pytest.approx(y * 0.8 + 2 * d - d * 0.8 / math.tan(0.4), abs=1e-12)


def test_b_helical_rise_along_the_axis():
    d, y, theta, lift = 9.0, 4.0, 0.7, 3.0
    flat, _ = _eval(blocks.length_b, *_landsmeer_points(d, y, theta))
    lifted, _ = _eval(blocks.length_b, *_landsmeer_points(d, y, theta, lift=lift))
    assert lifted == pytest.approx(math.hypot(flat, lift), abs=1e-12)


def test_b_margin_negative_when_the_arc_no_longer_fits():
    d, y = 5.0, 10.0
    limit = 2 * math.atan(d / y)
    assert _eval(blocks.length_b, *_landsmeer_points(d, y, 0.95 * limit))[1] > 0
    assert _eval(blocks.length_b, *_landsmeer_points(d, y, 1.05 * limit))[1] < 0


def test_e_is_an_arc_of_radius_1_3_chords():
    p0, p1, joint = np.array([0.0, 0.0, 0.0]), np.array([3.0, 4.0, 0.0]), np.array([1.5, 2.0, 5.0])
    length, _ = _eval(blocks.length_e, p0, p1)
    assert length == pytest.approx(blocks.E_LENGTH_RATIO * 5.0, abs=1e-12)
    pts = blocks.sample_e(p0, p1, joint, n=4001)
    np.testing.assert_allclose(pts[0], p0, atol=1e-12)
    np.testing.assert_allclose(pts[-1], p1, atol=1e-12)
    poly = np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()
    assert poly == pytest.approx(length, rel=1e-6)
    # every sample is 1.3 chords from one centre, on the side away from the joint
    centre = 0.5 * (p0 + p1) - (pts[2000] - 0.5 * (p0 + p1)) / np.linalg.norm(
        pts[2000] - 0.5 * (p0 + p1)
    ) * 6.5 * math.cos(math.asin(1 / 2.6))
    np.testing.assert_allclose(np.linalg.norm(pts - centre, axis=1), 6.5, atol=1e-9)
    assert np.linalg.norm(pts[2000] - joint) > np.linalg.norm(0.5 * (p0 + p1) - joint)


def test_f_is_c1_with_its_neighbours_and_its_length_is_the_curve_length():
    before = np.array([-10.0, 1.0, 0.5])
    s, e = np.array([0.0, 0.0, 0.0]), np.array([12.0, -2.0, 1.0])
    after = np.array([20.0, -6.0, 0.0])
    pts = blocks.sample_f(before, s, e, after, n=20001)
    np.testing.assert_allclose(pts[0], s, atol=1e-12)
    np.testing.assert_allclose(pts[-1], e, atol=1e-12)
    t_start = (pts[1] - pts[0]) / np.linalg.norm(pts[1] - pts[0])
    t_end = (pts[-1] - pts[-2]) / np.linalg.norm(pts[-1] - pts[-2])
    np.testing.assert_allclose(t_start, (s - before) / np.linalg.norm(s - before), atol=1e-3)
    np.testing.assert_allclose(t_end, (after - e) / np.linalg.norm(after - e), atol=1e-3)
    length, margin = _eval(blocks.length_f, before, s, e, after)
    poly = np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()
    assert length == pytest.approx(poly, rel=1e-7)
    assert margin > 0


def test_f_planar_case_is_the_papers_quartic():
    # tangents and chord in the x-y plane: Y = A X^4 + B X^2 + C X + D with D = 0
    before, s, e, after = (
        np.array(v, dtype=float) for v in ([-5, -1, 0], [0, 0, 0], [10, 0, 0], [15, -2, 0])
    )
    pts = blocks.sample_f(before, s, e, after, n=50)
    assert np.allclose(pts[:, 2], 0.0)
    x, y = pts[:, 0], pts[:, 1]
    coef = np.linalg.lstsq(np.vstack([x**4, x**2, x, np.ones_like(x)]).T, y, rcond=None)[0]
    m1, m2 = 0.2, -0.4  # slopes of the neighbours
    np.testing.assert_allclose(coef, [(m1 + m2) / 2000, -(3 * m1 + m2) / 20, m1, 0.0], atol=1e-12)


def test_f_margin_negative_for_a_tangent_turned_back():
    before, s, e, after = (
        np.array(v, dtype=float) for v in ([5, -1, 0], [0, 0, 0], [10, 0, 0], [15, 0, 0])
    )
    assert _eval(blocks.length_f, before, s, e, after)[1] < 0


@pytest.mark.parametrize("theta", [0.3, 0.9, -0.5])
def test_b_display_path_is_the_model_arc(theta):
    pts = _landsmeer_points(9.0, 4.0, theta, lift=2.0)
    length, _ = _eval(blocks.length_b, *pts)
    path = blocks.sample_b(*pts, n=4001)
    np.testing.assert_allclose(path[0], pts[1], atol=1e-12)
    np.testing.assert_allclose(path[-1], pts[2], atol=1e-12)
    planar = path.copy()
    planar[:, 2] = 0.0
    flat = np.linalg.norm(np.diff(planar, axis=0), axis=1).sum()
    assert math.hypot(flat, 2.0) == pytest.approx(length, rel=1e-6)
    helix = np.linalg.norm(np.diff(path, axis=0), axis=1).sum()
    assert helix == pytest.approx(length, rel=1e-6)


def test_every_block_kind_is_registered_once_in_its_own_module():
    """The registry is the one list of kinds, in the tendon files' alphabet (the order every
    choice list shows); each kind lives in the module named after it with all its rules (its
    length, its drawing), and the geometry error names every kind's failure."""
    import importlib

    from fivelink import blocks

    assert list(blocks.BLOCK_KINDS) == ["A", "B", "E", "F", "W", "S"]
    for letter, kind in blocks.BLOCK_KINDS.items():
        module = importlib.import_module(f"fivelink.blocks.{letter.lower()}")
        assert kind.length.__module__ == module.__name__ and kind.invalid, letter
        assert kind.sample.__module__ == module.__name__, letter

    def having(flag):
        return [k for k, v in blocks.BLOCK_KINDS.items() if getattr(v, flag)]

    assert having("polyline") == ["A"]
    assert having("needs_joint") == ["B", "E"]
    assert having("needs_tangents") == ["B", "F"]
    assert having("hinge_nodes") == ["B"]
    assert having("has_radius") == ["W", "S"]
    # the exports' and the transfers' rules (fivelink.export, fivelink.io.transfers, whatif)
    assert having("geometry_path") == ["A", "W", "S"]  # an OpenSim GeometryPath holds them
    assert having("wrap") == ["W", "S"]  # over a surface: WrapCylinder / WrapSphere, geoms
    assert having("lepton") == ["A", "E", "W"]  # closed form; the others fitted
    assert having("mujoco") == ["A", "E", "W", "S"]  # the others as fitted strands
    assert having("rest_from") == ["A"]  # a transfer may join inside it
    for letter, kind in blocks.BLOCK_KINDS.items():
        for rule in ("wrap", "lepton", "mujoco", "rest_from", "join"):
            fn = getattr(kind, rule)
            module = f"fivelink.blocks.{letter.lower()}"
            assert fn is None or fn.__module__ in (module, "fivelink.blocks.registry"), rule


@pytest.fixture
def kind_z():
    """A kind registered from outside the package: a chord that names the hinge it crosses
    and is drawn through that hinge's axis point (removed again after the test)."""
    from fivelink.blocks import BLOCK_KINDS, BlockKind, register

    kind = register(
        BlockKind(
            "Z",
            "a chord over a named hinge (a test's kind)",
            lambda b, pos, radius: blocks.length_a([pos[p] for p in b.points]),
            lambda b, at, dofs, pts, dirs: np.array(
                [at(b.points[0]), pts[dofs.index(b.joint)], at(b.points[1])]
            ),
            needs_joint=True,
            invalid="a zero-length chord",
        )
    )
    yield kind
    del BLOCK_KINDS["Z"]


def test_a_new_kind_is_read_checked_measured_and_drawn_from_its_registration(
    kind_z, thumb, tmp_path
):
    """Adding a kind is its registration: the tendon-file reader, the data objects' check,
    the path length and the 3D view take its rules from the registered object."""
    import dataclasses
    from types import SimpleNamespace

    from fivelink import io
    from fivelink.exceptions import DataFileError, InvalidValue
    from fivelink.model import body_placements, dof_axes
    from fivelink.resources import data_dir
    from fivelink.view.scene import tendon_polyline

    text = (data_dir("tendons") / "ADP.toml").read_text()
    assert text.count('kind = "A"') == 1 and text.count('pattern = "A"') == 1
    text = text.replace('pattern = "A"', 'pattern = "Z"')
    (tmp_path / "ADP.toml").write_text(text.replace('kind = "A"', 'kind = "Z"'))
    with pytest.raises(DataFileError, match=r"missing key 'blocks\[0\]\.joint' \(block Z crosses"):
        io.load_tendon(tmp_path / "ADP.toml")
    (tmp_path / "ADP.toml").write_text(text.replace('kind = "A"', 'kind = "Z"\njoint = "mp_fe"'))
    t = io.load_tendon(tmp_path / "ADP.toml")
    assert [(b.kind, b.joint) for b in t.blocks] == [("Z", "mp_fe")]
    with pytest.raises(InvalidValue, match="block Z needs its hinge, one of cmc_fe"):
        dataclasses.replace(t, blocks=(dataclasses.replace(t.blocks[0], joint=None),))
    (tmp_path / "ADP.toml").write_text(text.replace('kind = "A"', 'kind = "Y"'))
    with pytest.raises(DataFileError, match="'Y' is not one of A, B, E, F, W, S, Z$"):
        io.load_tendon(tmp_path / "ADP.toml")

    pos = {p.name: ca.SX.sym(p.name, 3) for p in t.points}
    length, margins = blocks.tendon_length(t, pos)
    f = ca.Function("f", list(pos.values()), [length, margins[0]])
    ends = [p.position for p in t.points]
    chord = float(np.linalg.norm(ends[1] - ends[0]))
    assert [float(v) for v in f(*ends)] == pytest.approx([chord, chord], rel=1e-12)

    q = np.zeros(len(thumb.dof_names))
    placements = body_placements(thumb, q)
    axis_pts, axis_dirs = dof_axes(thumb, placements)
    line = tendon_polyline(SimpleNamespace(thumb=thumb), t, placements, axis_pts, axis_dirs)
    assert line.shape == (3, 3)
    np.testing.assert_array_equal(line[1], axis_pts[thumb.dof_names.index("mp_fe")])
