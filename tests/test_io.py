"""Bad data files are one clear error naming the file and the key."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest

import fivelink as fl
from fivelink.exceptions import DataFileError, UnknownName
from fivelink.resources import data_dir


def _copy(tmp_path: Path, kind: str) -> Path:
    dst = tmp_path / kind
    shutil.copytree(data_dir(kind), dst)
    return dst


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, 1))


def test_every_number_carries_its_source(skeleton, tendons, task_postures):
    for j in skeleton.joints:
        assert j.source and j.range_source
    for lm in skeleton.landmarks.values():
        assert lm.source
    for t in tendons:
        for p in t.points:
            assert p.source.strip()
        assert all(t.pcsa_source.values())
    for p in task_postures.values():
        assert p.angles_source.startswith("estimate")
        assert p.load is not None and p.load.source


def test_estimates_are_labelled(tendons):
    """A point that is not a RUHM node or a derived mean of RUHM nodes says 'estimate'."""
    for t in tendons:
        for p in t.points:
            s = p.source
            assert s.startswith(("RUHM", "DERIVED", "estimate")), (t.name, p.name, s)
            if "moved" in s:
                assert "estimate" in s


def test_paper_patterns(tendons):
    """The paper's block patterns, except where a sourced RUHM wrap cylinder crosses the IP
    (W instead of the paper's F, said in the tendon's pattern note)."""
    patterns = {t.name: t.pattern for t in tendons}
    for name in ("FPL", "EPL"):
        t = next(t for t in tendons if t.name == name)
        assert t.pattern.endswith("W") and "F arc" in t.pattern_note and "RUHM" in t.pattern_note
    assert patterns == {
        "FPL": "ABAW",
        "EPL": "EAFAW",
        "EPB": "EAFA",
        "FPB": "A",
        "OPP": "A",
        "ADP": "A",
        "APL": "A",
        "APB": "A",
        "FDI": "A",
    }


def test_pcsa_sets(tendons):
    for t in tendons:
        assert set(t.pcsa) == set(fl.PCSA_SETS)
        assert all(v > 0 for v in t.pcsa.values())


def test_unknown_names_list_the_valid_choices():
    with pytest.raises(
        UnknownName, match="Unknown posture 'fist'. Available: key-pinch, screwdriver"
    ):
        fl.load_posture("fist")
    with pytest.raises(UnknownName, match="Unknown tendon 'XYZ'. Available: ADP, APB"):
        fl.load_tendon("XYZ")


def test_non_unit_axis(tmp_path):
    models = _copy(tmp_path, "models")
    _edit(
        models / "hollister-ruhm.toml", "direction = [0.0, 0.0, 1.0]", "direction = [0.0, 0.0, 1.1]"
    )
    with pytest.raises(
        DataFileError,
        match=r"ruhm.toml: key 'joints.cmc_fe.direction': direction must be a unit vector",
    ):
        fl.load_skeleton("hollister-ruhm", models)


def test_nan_in_a_file(tmp_path):
    models = _copy(tmp_path, "models")
    _edit(
        models / "hollister-ruhm.toml",
        "point_mm = [0.0, 27.128, 0.0]",
        "point_mm = [nan, 27.128, 0.0]",
    )
    with pytest.raises(DataFileError, match=r"'joints.cmc_fe.point_mm': expected finite numbers"):
        fl.load_skeleton("hollister-ruhm", models)


def test_negative_pcsa(tmp_path):
    tendons = _copy(tmp_path, "tendons")
    _edit(tendons / "FPL.toml", "jacobson-lieber = 1.70", "jacobson-lieber = -1.70")
    with pytest.raises(
        DataFileError, match=r"FPL.toml: key 'pcsa_cm2.jacobson-lieber': must be > 0"
    ):
        fl.load_tendons(tendons)


def test_missing_key(tmp_path):
    tendons = _copy(tmp_path, "tendons")
    _edit(tendons / "APL.toml", 'body = "metacarpal"\n', "")
    with pytest.raises(DataFileError, match=r"APL.toml: missing key 'points\[1\].body'"):
        fl.load_tendon("APL", tendons)


def test_malformed_toml(tmp_path):
    tendons = _copy(tmp_path, "tendons")
    (tendons / "APB.toml").write_text("name = \n")
    with pytest.raises(DataFileError, match=r"APB.toml: malformed TOML"):
        fl.load_tendon("APB", tendons)


def test_pattern_must_match_blocks(tmp_path):
    tendons = _copy(tmp_path, "tendons")
    _edit(tendons / "FPL.toml", 'pattern = "ABAW"', 'pattern = "ABA"')
    with pytest.raises(DataFileError, match="'ABA' does not match the blocks \\('ABAW'\\)"):
        fl.load_tendon("FPL", tendons)


def test_unknown_body_and_point(tmp_path):
    tendons = _copy(tmp_path, "tendons")
    _edit(tendons / "OPP.toml", 'body = "metacarpal"', 'body = "radius"')
    with pytest.raises(DataFileError, match="'radius' is not one of trapezium, cmc_link"):
        fl.load_tendon("OPP", tendons)
    _edit(
        tendons / "APL.toml",
        'points = ["first_compartment", "insertion"]',
        'points = ["first_compartment", "nowhere"]',
    )
    with pytest.raises(DataFileError, match="unknown control point 'nowhere'"):
        fl.load_tendon("APL", tendons)


def test_posture_angle_unknown_joint(tmp_path):
    postures = _copy(tmp_path, "postures")
    _edit(postures / "key-pinch.toml", "ip_fe = 20.0", "ip_fe = 20.0\ndip = 3.0")
    with pytest.raises(DataFileError, match="'angles_deg.dip': unknown joint; valid: cmc_fe"):
        fl.load_posture("key-pinch", postures)


def test_load_direction_must_be_unit(tmp_path):
    postures = _copy(tmp_path, "postures")
    _edit(
        postures / "key-pinch.toml", "direction = [-1.0, 0.0, 0.0]", "direction = [-1.0, 0.0, 1.0]"
    )
    with pytest.raises(DataFileError, match="'load.direction': direction must be a unit vector"):
        fl.load_posture("key-pinch", postures)


def test_load_direction_as_an_angle_in_a_plane(tmp_path):
    p = fl.load_posture("wide-grasp")
    assert p.load.angle == pytest.approx(0.0)
    np.testing.assert_allclose(p.load.direction, [0.0, 0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(p.load.turned(np.radians(90.0)).direction, [-1, 0, 0], atol=1e-15)
    old = fl.load_posture("alternatives/wide-grasp-45deg")
    assert old.name == "wide-grasp-45deg" and old.load.angle == pytest.approx(np.radians(45.0))
    np.testing.assert_allclose(old.load.direction, [-(0.5**0.5), 0.0, 0.5**0.5], atol=1e-15)
    postures = _copy(tmp_path, "postures")
    _edit(
        postures / "wide-grasp.toml",
        "direction_toward = [-1.0, 0.0, 0.0]",
        "direction_toward = [0.0, 0.0, 2.0]",
    )
    with pytest.raises(DataFileError, match="direction_toward"):
        fl.load_posture("wide-grasp", postures)
    _edit(
        postures / "wide-grasp.toml",
        "direction_toward = [0.0, 0.0, 2.0]",
        "direction_toward = [-1.0, 0.0, 0.0]\ndirection = [1.0, 0.0, 0.0]",
    )
    with pytest.raises(DataFileError, match="not both"):
        fl.load_posture("wide-grasp", postures)
    with pytest.raises(fl.exceptions.InvalidValue, match="fixed vector"):
        fl.load_posture("key-pinch").load.turned(0.0)


def test_wide_grasp_load_is_the_inward_surface_normal_at_its_contact():
    """The default wide-grasp load points from the contact landmark into the bone: the inward
    normal of RUHM's P2 contact ellipsoid (centred at the P2 origin) at its ulnar apex."""
    skel = fl.load_skeleton()
    p = fl.load_posture("wide-grasp")
    marks = skel.landmarks
    np.testing.assert_array_equal(p.load.point, marks["p2_ulnar"].position)
    inward = marks["p2_origin"].position - marks["p2_ulnar"].position
    np.testing.assert_allclose(p.load.direction, inward / np.linalg.norm(inward), atol=1e-15)
    # and the 45 deg alternative is the same load turned in the same plane
    old = fl.load_posture("alternatives/wide-grasp-45deg")
    np.testing.assert_allclose(
        p.load.turned(np.radians(45.0)).direction, old.load.direction, atol=1e-15
    )
    assert "alternatives/wide-grasp-45deg" not in fl.io.available("postures")


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ('direction_from_landmark = "p2_origin"', None),
        ('direction_from_landmark = "nowhere"', "unknown landmark 'nowhere'; valid: "),
        (
            'direction_from_landmark = "p1_head_surface"',
            "is on proximal_phalanx, not distal_phalanx",
        ),
        ('direction_from_landmark = "p2_ulnar"', "mm from the load point; it must be at least 0.5"),
        (
            'direction_from_landmark = "p2_origin"\ndirection_from = [0.0, 0.0, 1.0]',
            "give either direction_from or direction_from_landmark, not both",
        ),
        (
            'direction_from_landmark = "p2_origin"\ndirection = [0.0, 0.0, 1.0]',
            "give either direction or direction_angle_deg, not both",
        ),
    ],
)
def test_direction_from_landmark_is_validated(tmp_path, edit, message):
    postures = _copy(tmp_path, "postures")
    _edit(postures / "wide-grasp.toml", 'direction_from_landmark = "p2_origin"', edit)
    if message is None:
        assert fl.load_posture("wide-grasp", postures).load.direction[2] == pytest.approx(1.0)
        return
    with pytest.raises(DataFileError, match=re.escape(message)):
        fl.load_posture("wide-grasp", postures)


def test_direction_from_landmark_needs_its_plane(tmp_path):
    postures = _copy(tmp_path, "postures")
    _edit(postures / "wide-grasp.toml", "direction_angle_deg = 0.0\n", "")
    with pytest.raises(DataFileError, match="goes with direction_toward and direction_angle_deg"):
        fl.load_posture("wide-grasp", postures)


def test_a_tendon_built_in_python_is_validated(tendons):
    import dataclasses

    from fivelink.exceptions import InvalidValue
    from fivelink.spec import Block

    fpl = tendons[0]
    with pytest.raises(InvalidValue, match="ASCII identifier"):
        dataclasses.replace(fpl, name="FPL-2")
    with pytest.raises(InvalidValue, match="undefined points"):
        dataclasses.replace(
            fpl, blocks=(Block("A", ("nowhere", fpl.points[-1].name)),), pattern="A"
        )
    with pytest.raises(InvalidValue, match="does not match the blocks"):
        dataclasses.replace(fpl, pattern="A")
    with pytest.raises(InvalidValue, match="PCSA must be positive"):
        dataclasses.replace(fpl, pcsa={k: 0.0 for k in fpl.pcsa})


def test_a_tendon_file_with_a_non_identifier_name_is_one_error_line(tmp_path):
    from fivelink.cli import main

    d = tmp_path / "tendons"
    shutil.copytree(data_dir("tendons"), d)
    text = (d / "FPL.toml").read_text().replace('name = "FPL"', 'name = "FPL-2"', 1)
    (d / "FPL.toml").unlink()
    (d / "FPL-2.toml").write_text(text)
    with pytest.raises(DataFileError, match="FPL-2.toml: tendon 'FPL-2': the name must be"):
        fl.load_tendons(d)
    assert main(["moment-arms", "key-pinch", "--tendons", str(d)]) == 1


def test_a_load_on_a_body_the_kernel_does_not_load_is_an_error(tmp_path):
    # the kernel applies the load to the distal phalanx: a load declared on another body is an
    # error (it was solved as if on the distal phalanx), from a file and from the API
    import dataclasses

    from fivelink.exceptions import FivelinkError

    src = (data_dir("postures") / "key-pinch.toml").read_text()
    assert 'body = "distal_phalanx"' in src
    bad = tmp_path / "p.toml"
    bad.write_text(src.replace('body = "distal_phalanx"', 'body = "proximal_phalanx"'))
    with pytest.raises(FivelinkError, match="'proximal_phalanx' is not one of distal_phalanx"):
        fl.load_posture(str(bad))
    pm = fl.compile_paths(fl.build_thumb_model(fl.load_skeleton()), fl.load_tendons())
    p = fl.load_posture("key-pinch")
    moved = dataclasses.replace(p, load=dataclasses.replace(p.load, body="metacarpal"))
    with pytest.raises(FivelinkError, match="a load on metacarpal is not modelled"):
        fl.run_posture(pm, moved)
