"""The carpus model (paper 002): geometry input, just-touching cartilage, ligament rest
lengths and law, rest without load, integrator agreement, determinism, the command line."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from fivelink.carpus import build_carpus_model, load_geometry, parameter_check, simulate
from fivelink.carpus.geometry import BONES, DEFAULT_DIR
from fivelink.cli import main
from fivelink.exceptions import DataFileError, InvalidValue


@pytest.fixture(scope="module")
def model():
    return build_carpus_model()


def test_default_geometry_has_every_bone_in_every_posture():
    g = load_geometry()
    assert set(g.meshes) == set(BONES)
    assert g.reference == "neutral" and len(g.postures) == 8
    for poses in g.postures.values():
        for p in poses.values():
            np.testing.assert_allclose(p.rotation @ p.rotation.T, np.eye(3), atol=1e-9)
    # each carpal by its own kinematics (was: MyoArm's one block, which left the intercarpal
    # bundles constant); the data says the regression is a population mean
    assert "population mean" in g.limitation
    rel = [p["scaphoid"].rotation.T @ p["capitate"].rotation for p in g.postures.values()]
    assert max(np.abs(r - np.eye(3)).max() for r in rel) > 0.05


def test_geometry_errors_name_the_problem(tmp_path):
    with pytest.raises(DataFileError, match="no geometry.toml"):
        load_geometry(tmp_path)
    d = tmp_path / "g"
    shutil.copytree(DEFAULT_DIR, d)
    text = (d / "geometry.toml").read_text()
    import re

    bad = "rotation = [[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]"
    (d / "geometry.toml").write_text(
        re.sub(r"(\[postures\.extension\.scaphoid\]\n)rotation = [^\n]*", r"\g<1>" + bad, text)
    )
    with pytest.raises(DataFileError, match="rotation matrix"):
        load_geometry(d)
    (d / "geometry.toml").write_text(text)
    stl = d / "meshes" / "trapezoid.stl"
    data = stl.read_bytes()
    import struct

    n = struct.unpack("<I", data[80:84])[0]
    stl.write_bytes(
        data[:80] + struct.pack("<I", n - 1) + data[84 : 84 + 50 * (n - 1)]
    )  # a face off
    with pytest.raises(DataFileError, match="not closed"):
        load_geometry(d)
    stl.write_bytes(data)
    # issue 29: palmar = -radial is no frame (was a traceback after 30 s of building)
    (d / "geometry.toml").write_text(text.replace("palmar = [0.0, 0.0, -1.0]", "palmar = [-1.0, 0.0, 0.0]"))
    with pytest.raises(DataFileError, match="mutually orthogonal"):
        load_geometry(d)


def test_cartilage_just_touches_at_the_imaged_postures(model):
    weight = model.mass * 9.81
    for row in parameter_check(model):
        # the paper's check: the net wrench where the bone was imaged is of the order of its weight
        assert row["contact_N"] < weight, row
        assert row["force_N"] < 5 * weight, row


def test_rest_lengths_and_the_ligament_law(model):
    frac = model.tissue["ligaments"]["rest_fraction"]
    lim = model.limit_strain
    for f in model.fibres:
        assert f.rest == pytest.approx(frac * max(f.lengths.values()), rel=1e-12)
    rest, k = np.array([10e-3]), np.array([model.fibres[0].k])
    assert model.tension(np.array([9.9e-3]), rest, k)[0] == 0.0  # slack below the rest length
    e = 0.05
    assert model.tension(rest * (1 + e), rest, k)[0] == pytest.approx(k[0] * e**2, rel=1e-9)
    at, beyond = (
        model.tension(rest * (1 + lim), rest, k)[0],
        model.tension(rest * (1 + lim + 1e-3), rest, k)[0],
    )
    assert (beyond - at) / 1e-3 == pytest.approx(2 * k[0] * lim * model.rigid_factor, rel=1e-6)
    # K_lig [N/m^2] times the fibre's share of its bundle's cross-section (tissue.toml)
    lt = model.tissue["ligaments"]
    for b in model.tissue["bundle"]:
        f = next(f for f in model.fibres if f.bundle == b["name"])
        area = b["width_mm"] * b.get("thickness_mm", lt["thickness_mm"]) * 1e-6 / b["fibres"]
        assert f.k == pytest.approx(model.k_lig * area, rel=1e-12)
    assert len(model.bundles) == 15
    assert all(3 <= sum(f.bundle == b for f in model.fibres) <= 4 for b in model.bundles)


def test_without_gravity_or_ligaments_the_scaphoid_stays(model):
    s = simulate(model, posture="neutral", gravity="none", ligaments=False, t_end=0.5)
    assert s.displacement_mm < 1e-9 and abs(s.rotation_deg) < 1e-9


def test_the_two_integrators_agree_on_experiment_2(model):
    kw = dict(posture="neutral", gravity="palmar", ligaments=False, t_end=0.1)
    bdf = simulate(model, **kw)
    euler = simulate(model, method="euler", euler_step=1e-4, penalty=1.0, **kw)
    assert bdf.displacement_mm > 0.05  # it moved
    assert euler.displacement_mm == pytest.approx(bdf.displacement_mm, rel=0.03)
    assert euler.rotation_deg == pytest.approx(bdf.rotation_deg, rel=0.05, abs=0.05)


def test_simulation_is_deterministic(model):
    kw = dict(posture="extension", gravity="palmar", ligaments=True, t_end=0.3)
    a, b = simulate(model, **kw).to_dict(), simulate(model, **kw).to_dict()
    for d in (a, b):
        d.pop("wall_s")
    assert a == b


#: The scaphoid's mesh-frame placement (rotation, translation [m]) at experiment 4's first
#: re-solve (extension, gravity palmar, ligaments, t = 0.25 s), where fivelink 0.5's solver
#: cycled at its 300-iteration cap (the RSC fibre's nodes moving ~50 um an iteration).
CYCLED_AT = (
    [
        [0.9963825798579605, 0.05959918486836106, -0.06057798047658807],
        [-0.022057469776932376, 0.8697872143320329, 0.4929337377493673],
        [0.08206840185256856, -0.4898143923442319, 0.8679554357625835],
    ],
    [0.014578050590077675, -0.043427843953608714, -0.11967289764365642],
)


def test_a_warm_re_solve_that_cycled_converges_to_the_tight_reference(model):
    from fivelink.carpus.fibres import Fibres
    from fivelink.carpus.model import I_S, placements
    from fivelink.tissue.wrap import Placed, shortest_path

    fib = Fibres.start(model, "extension")
    rot, tr = placements(model, "extension")
    rot[I_S], tr[I_S] = np.array(CYCLED_AT[0]), np.array(CYCLED_AT[1])
    start = [p.nodes.copy() for p in fib.paths]
    fib.resolve(rot, tr)
    assert fib.resolves == len(fib.dynamic) > 0
    # measured: 31 of the 32 converge; one (another fibre) still cycles, by 0.3 um, and is
    # counted with its residual, as the simulation reports it
    bad = [p.residual for p in fib.paths if not p.converged]
    assert fib.unconverged == len(bad) <= 1
    assert fib.worst_residual == max(bad, default=0.0) < 1e-6
    f = model.fibres[fib.dynamic[0]]
    ia, ib = BONES.index(f.bone_a), BONES.index(f.bone_b)
    placed = [Placed(model.sdf[o], rot[BONES.index(o)], tr[BONES.index(o)]) for o in f.obstacles]
    a, b = rot[ia] @ f.point_a + tr[ia], rot[ib] @ f.point_b + tr[ib]
    ref = shortest_path(
        a, b, placed, clearance=model.clearance, start=start[0], tol=1e-11, max_iter=20000
    )
    assert fib.paths[0].converged and fib.paths[0].residual < 1e-7
    # the tolerance is on node moves (1e-7 m): the length is within that of the reference
    # (measured 0.07 um; fivelink 0.5's cycle moved it by ~1 um an iteration)
    assert ref.converged
    assert fib.paths[0].length == pytest.approx(ref.length, abs=1e-7)


def test_bad_inputs(model):
    with pytest.raises(InvalidValue, match="unknown posture"):
        simulate(model, posture="bogus")
    with pytest.raises(InvalidValue, match="gravity"):
        simulate(model, gravity="up")
    with pytest.raises(InvalidValue, match="t-end"):
        simulate(model, t_end=-1.0)


def test_cli_check_and_simulate(capsys, tmp_path):
    assert main(["carpus", "check", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    from fivelink.schemas import validate

    validate(out, "carpus-check")
    rows = out["postures"]  # now with each bundle's length range ("bundles")
    assert [r["posture"] for r in rows][0] == "neutral" and len(rows) == 8
    assert len(out["bundles"]) == 15 and all(b["range_mm"] >= 0 for b in out["bundles"])
    page, plot = tmp_path / "c.html", tmp_path / "c.png"
    argv = ["carpus", "simulate", "--pose", "extension", "--gravity", "palmar", "--t-end", "0.3"]
    assert main([*argv, "--json", "--html", str(page), "--plot", str(plot)]) == 0
    d = json.loads(capsys.readouterr().out)
    validate(d, "carpus-simulate")
    for key in (
        "translation_mm",
        "rotation_deg",
        "dislocated",
        "ligaments",
        "simulated_s",
        "wall_s",
    ):
        assert key in d
    assert set(d["ligaments"].values()) <= {"active", "limit", "slack"}
    assert d["simulated_s"] == pytest.approx(0.3)
    assert page.stat().st_size > 100_000 and plot.stat().st_size > 10_000
    assert main(["carpus", "simulate", "--pose", "bogus"]) != 0
    err = capsys.readouterr().err
    assert "unknown posture" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert main([*argv, "--plot", str(tmp_path / "c.txt")]) != 0  # checked before any work
    assert "--plot" in capsys.readouterr().err
    # issue 29 item 8: without ligaments no bundle is reported active
    short = ["carpus", "simulate", "--pose", "extension", "--gravity", "palmar", "--t-end", "0.02"]
    assert main([*short, "--no-ligaments"]) == 0
    out = capsys.readouterr().out
    assert "ligaments: off" in out and "active" not in out
    assert main([*short, "--no-ligaments", "--json"]) == 0
    assert set(json.loads(capsys.readouterr().out)["ligaments"].values()) == {"off"}


def test_the_batched_contact_equals_the_pairs_one_by_one(model):
    from scipy.spatial.transform import Rotation

    from fivelink.carpus.sim import I_S, placements, wrench
    from fivelink.tissue.contact import contact_wrench

    rot, tr = placements(model, "extension")
    r = Rotation.from_rotvec([0.01, -0.02, 0.015]).as_matrix() @ rot[I_S]
    c = r @ model.com + tr[I_S] + np.array([1e-4, -2e-4, 1.5e-4])  # pressed into its neighbours
    rot, tr = placements(model, "extension", r, c)
    w = wrench(model, rot, tr, None, np.zeros(3))
    force, moment = np.zeros(3), np.zeros(3)
    for name, active, passive in model.contacts:
        k = BONES.index(name)
        res = contact_wrench(
            active,
            rot[k].T @ rot[I_S],
            rot[k].T @ (tr[I_S] - tr[k]),
            passive,
            model.law,
            rot[k].T @ (c - tr[k]),
            sampled=True,
        )
        force += rot[k] @ res.force
        moment += rot[k] @ res.moment
        np.testing.assert_allclose(w.contact[name], rot[k] @ res.force, rtol=1e-12, atol=1e-15)
    assert np.linalg.norm(force) > 1.0  # a real contact load
    np.testing.assert_allclose(w.force, force, rtol=1e-12)
    np.testing.assert_allclose(w.moment, moment, rtol=1e-12, atol=1e-15)


def test_the_readme_table_is_the_measured_one(model):
    """`carpus paper --markdown`: the parameter check and each run against the paper."""
    from fivelink.report.carpus import paper_markdown

    s = simulate(model, posture="neutral", gravity="palmar", ligaments=False, t_end=0.05)
    runs = [("2 neutral, palmar", s, (1.41, 1.45), "stays")]
    text = paper_markdown(parameter_check(model), model.mass, runs)
    lines = text.splitlines()
    assert lines[0].startswith("| experiment |") and lines[2].startswith("| 1: net force")
    assert lines[3].startswith("| 2: neutral, palmar, 0.05 s | ")
    assert f"{s.translation_mm:+.2f}, {s.rotation_deg:+.2f}" in lines[3]
    assert lines[-1] == f"Outcomes that agree with the paper: {0 if s.dislocated else 1} of 1."


def test_the_page_names_the_bones_and_bundles_and_opens_the_time_control(model, tmp_path):
    from fivelink.carpus.view import carpus_scene, write_carpus_html
    from fivelink.view.scene import Segment

    s = simulate(model, posture="extension", gravity="palmar", ligaments=True, t_end=0.05)
    scene = carpus_scene(model, s, s.fibres)
    texts = [lb.text for lb in scene.labels]
    assert set(BONES) <= set(texts)
    assert {"radial", "distal", "palmar"} <= set(texts)  # the triad's
    assert {model.fibres[k].bundle for k in s.fibres.dynamic} <= set(texts)
    assert sum(isinstance(i, Segment) for i in scene.items.values()) == 3
    assert scene.colourbar is not None and scene.colourbar.max_n > 0
    page = tmp_path / "p.html"
    write_carpus_html(model, s, s.fibres, page)
    text = page.read_text()  # the page's own play / pause button and time slider
    assert 'id="fivelink-play"' in text and 'id="fivelink-time"' in text


def test_fibres_solved_together_are_the_fibres_solved_one_by_one(model):
    """shortest_paths (every fibre in one relaxation, one look-up per bone for all) gives each
    fibre the path it has alone: each node's update reads only its own fibre's nodes."""
    from fivelink.tissue.wrap import Placed, shortest_path, shortest_paths

    geo = model.geometry
    poses = geo.postures["flexion-ulnar"]
    placed = [Placed(model.sdf[o], poses[o].rotation, poses[o].translation) for o in BONES]
    fib = [f for f in model.fibres if len(f.obstacles) >= 3][:6]
    assert len(fib) == 6
    ends = [(poses[f.bone_a].apply(f.point_a), poses[f.bone_b].apply(f.point_b)) for f in fib]
    obstacles = [[BONES.index(o) for o in f.obstacles] for f in fib]
    starts = [f.paths["flexion"].nodes for f in fib]
    for warm in (True, False):
        together = shortest_paths(
            ends, placed, obstacles, clearance=model.clearance, starts=starts if warm else None
        )
        for k in range(len(fib)):
            alone = shortest_path(
                *ends[k],
                [placed[j] for j in obstacles[k]],
                clearance=model.clearance,
                start=starts[k] if warm else None,
            )
            assert together[k].nodes.shape == alone.nodes.shape
            assert np.allclose(together[k].nodes, alone.nodes, rtol=0.0, atol=1e-12)
            assert (together[k].contact == alone.contact).all()
            assert together[k].converged == alone.converged
    with pytest.raises(ValueError, match="increasing"):
        shortest_paths(ends[:1], placed, [[2, 1]])


@pytest.mark.parametrize("n_out", [1, 0, -3, 2.5, True])
def test_output_count_is_checked(model, n_out):
    # n_out = 1 divided by zero in the Euler scheme, 0 failed in the integrator
    for method in ("bdf", "euler"):
        with pytest.raises(InvalidValue, match="n_out must be a whole number"):
            simulate(model, posture="neutral", method=method, n_out=n_out, t_end=0.1)
