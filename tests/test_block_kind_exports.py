"""A block kind registered from outside the package is exported and re-routed by the rules it
registers, with no change to the exporters or the what-ifs: OpenSim writes it with the Lepton
form it chose (its length exactly), MuJoCo with the path it chose (its length and moment arms
exactly), and a tendon transfer joins the path inside it only if the kind says how."""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import fivelink as fl
from fivelink import blocks
from fivelink.spec import JOINT_NAMES, Block
from tests.test_export import evaluate

LETTER = "D"  # a letter no other test registers (the compiled kernel is keyed by it, and its file)


def _doubled(points):
    """Twice the polyline through ``points`` (a tendon doubled back over pulleys)."""
    length, margin = blocks.length_a(points)
    return 2 * length, margin


@pytest.fixture
def doubled():
    """A test's kind: a polyline doubled back over pulleys, twice its length. Its OpenSim
    form is its own length function written out in Lepton, its MuJoCo path its sites on a
    branch behind a pulley of divisor 1/2 (removed again after the test)."""
    kind = blocks.register(
        blocks.BlockKind(
            LETTER,
            "a polyline doubled over pulleys (a test's kind)",
            lambda b, pos, radius: _doubled([pos[p] for p in b.points]),
            lambda b, at, *_: np.array([at(p) for p in b.points]),
            polyline=True,
            invalid="a zero-length segment",
            lepton=lambda t, k, forms, prefix: forms.closed_form(t, k, prefix),
            mujoco=lambda t, b, out: out.branch([out.site(p) for p in b.points], divisor=0.5),
        )
    )
    yield kind
    del blocks.BLOCK_KINDS[LETTER]


@pytest.fixture
def over(doubled, thumb, tendons):
    """FPB straight to its via point, then doubled to its insertion, compiled."""
    t = next(x for x in tendons if x.name == "FPB")
    new = dataclasses.replace(
        t,
        pattern="A" + LETTER,
        blocks=(Block("A", ("origin", "via")), Block(LETTER, ("via", "insertion"))),
    )
    return fl.compile_paths(thumb, [new])


@pytest.fixture
def postures(thumb):
    return np.random.default_rng(5).uniform(thumb.skeleton.lower, thumb.skeleton.upper, (40, 5))


def test_its_length_is_its_own(over, postures):
    """The kind's length function is the path's: the straight part plus twice the chord."""
    from fivelink.model import body_placements, point_in_world

    thumb, t = over.thumb, over.tendons[0]
    lengths, _ = fl.paths.moment_arms_batch(over, postures)
    pts = {p.name: p for p in t.points}
    for q, got in zip(postures, lengths[:, 0], strict=True):
        pl = body_placements(thumb, q)
        at = {n: point_in_world(thumb, pl, p.body, p.position) for n, p in pts.items()}
        want = np.linalg.norm(at["via"] - at["origin"]) + 2 * np.linalg.norm(
            at["insertion"] - at["via"]
        )
        assert got == pytest.approx(want, rel=1e-12)


def test_opensim_writes_it_in_the_lepton_form_it_registered(over, postures):
    from fivelink.export import export_osim

    exp = export_osim(over, actuators="path", geometry_dir=None)
    # not held by a GeometryPath (it did not say so): a function-based path, nothing fitted
    assert exp.function_muscles == ("FPB",) and exp.fits == {} and exp.approximate == ()
    assert exp.closed_form == ("A", LETTER)
    model = ET.fromstring(exp.xml.split("\n", 1)[1]).find("Model")
    assert f"A and {LETTER} blocks in closed form (" in model.find("credits").text
    fn = model.find(".//FunctionBasedPath/length_function/ExpressionBasedFunction")
    values = {n: postures[:, j] for j, n in enumerate(JOINT_NAMES)}
    lengths, _ = fl.paths.moment_arms_batch(over, postures)
    got = evaluate(fn.find("expression").text, values)
    np.testing.assert_allclose(got, lengths[:, 0], rtol=0, atol=1e-15)
    # --paths points: straight segments through its points (approximate), no wrap object
    points = export_osim(over, paths="points", actuators="path", geometry_dir=None)
    assert points.approximate == ("FPB",) and "WrapObjectSet" not in points.xml


def test_mujoco_holds_it_by_the_path_it_registered(over, postures):
    mujoco = pytest.importorskip("mujoco")
    from fivelink.export.mjcf import export_mjcf
    from fivelink.export.mujoco_eval import tendon_geometry

    exp = export_mjcf(over)
    assert exp.exact == ("FPB",) and exp.fits == {}
    assert f"exact paths (A, {LETTER}, E, S, W blocks): FPB" in exp.report()
    spatial = ET.fromstring(exp.xml).find("tendon/spatial")
    assert [e.get("divisor") for e in spatial if e.tag == "pulley"] == ["0.5"]
    m = mujoco.MjModel.from_xml_string(exp.xml)
    d = mujoco.MjData(m)
    lengths, arms = fl.paths.moment_arms_batch(over, postures)
    for q, length, arm in zip(postures, lengths[:, 0], arms[:, 0], strict=True):
        got_length, got_arm, _ = tendon_geometry(m, d, q)
        assert got_length[0] == pytest.approx(length, abs=1e-15)
        np.testing.assert_allclose(got_arm[0], arm, rtol=0, atol=1e-12)


def test_a_transfer_joins_inside_it_only_if_the_kind_says_how(doubled, tendons):
    from fivelink.exceptions import DataFileError
    from fivelink.io.transfers import recipient_tail

    t = next(x for x in tendons if x.name == "FPB")
    rec = dataclasses.replace(
        t, pattern=LETTER, blocks=(Block(LETTER, ("origin", "via", "insertion")),)
    )
    with pytest.raises(DataFileError, match=f"'via' lies inside a {LETTER} block of FPB"):
        recipient_tail(rec, "via", "transfer.toml")
    blocks.BLOCK_KINDS[LETTER] = dataclasses.replace(
        doubled, rest_from=lambda b, k: dataclasses.replace(b, points=b.points[k:])
    )
    assert recipient_tail(rec, "via", "transfer.toml") == [Block(LETTER, ("via", "insertion"))]
    # joining at a block's ends needs no rule
    assert recipient_tail(rec, "origin", "transfer.toml") == list(rec.blocks)
