"""The OpenSim export without OpenSim: the polynomial convention, the fit, the XML's
structure, the setup files and the command-line errors (tests/opensim runs OpenSim on it)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from fivelink.cli import main
from fivelink.export import export_osim, write_osim_setup
from fivelink.export.osim import ARM_TOL_MM
from fivelink.export.polyfit import basis, basis_gradient, exponents
from fivelink.spec import JOINT_NAMES


def test_exponent_order_is_opensims():
    # measured in OpenSim 4.6: coefficients 1..6 of a 2-D order-2 polynomial evaluate as
    # 1 + 2y + 3y^2 + 4x + 5xy + 6x^2
    assert exponents(2, 2) == ((0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (2, 0))
    assert len(exponents(5, 4)) == 126  # C(9, 4)


def test_basis_gradient_equals_finite_differences():
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, (4, 3))
    g = basis_gradient(x, 4)
    h = 1e-6
    for d in range(3):
        e = np.zeros(3)
        e[d] = h
        fd = (basis(x + e, 4) - basis(x - e, 4)) / (2 * h)
        np.testing.assert_allclose(g[:, d, :], fd, atol=1e-8)


def test_export_structure_and_fits(paths):
    exp = export_osim(paths)
    root = ET.fromstring(exp.xml.split("\n", 1)[1])
    model = root.find("Model")
    assert [b.get("name") for b in model.iter("Body")] == list(paths.thumb.bodies)
    coords = [c.get("name") for c in model.iter("Coordinate")]
    assert coords == ["cmc_fe", "cmc_aa", "mp_fe", "mp_aa", "ip_fe"]
    muscles = list(model.iter("Millard2012EquilibriumMuscle"))
    assert [a.get("name") for a in muscles] == list(paths.names)
    assert not list(model.iter("PathActuator"))
    assert len(list(model.iter("CoordinateActuator"))) == 5
    # straight muscles are path points, the others function-based: only their B and F
    # blocks fitted (one polynomial per block), within the target, with their errors reported
    assert set(exp.function_muscles) == {"FPL", "EPL", "EPB"}
    assert set(exp.path_point_muscles) == set(paths.names) - set(exp.function_muscles)
    assert {m: set(f) for m, f in exp.fits.items()} == {"FPL": {1}, "EPL": {2}, "EPB": {2}}
    for name, fs in exp.fits.items():
        for f in fs.values():
            assert f.arm_max_mm <= ARM_TOL_MM and set(f.coordinates) == {2, 3}, name
        assert name in model.find("credits").text
    assert len(list(model.iter("ExpressionBasedFunction"))) == 3


def evaluate(expression: str, values: dict[str, np.ndarray]) -> np.ndarray:
    """Evaluate a Lepton expression with definitions (as fivelink.export.lepton writes them)
    in numpy: the independent check of the text OpenSim reads."""
    parts = [s.strip() for s in expression.split(";")]
    env: dict[str, object] = {
        "sqrt": np.sqrt,
        "sin": np.sin,
        "cos": np.cos,
        "tan": np.tan,
        "asin": np.arcsin,
        "acos": np.arccos,
        "atan": np.arctan,
        "exp": np.exp,
        "log": np.log,
        "abs": np.abs,
        "min": np.minimum,
        "max": np.maximum,
        "step": lambda x: np.where(np.asarray(x) >= 0, 1.0, 0.0),
    }
    env.update(values)
    defs = dict(d.split(" = ", 1) for d in parts[1:])
    cache: dict[str, object] = {}

    def get(name: str):
        if name not in cache:
            cache[name] = eval(defs[name].replace("^", "**"), {"__builtins__": {}}, scope)  # noqa: S307
        return cache[name]

    class Scope(dict):
        def __missing__(self, key):
            if key in defs:
                return get(key)
            raise KeyError(key)

    scope = Scope(env)
    return np.asarray(eval(parts[0].replace("^", "**"), {"__builtins__": {}}, scope))  # noqa: S307


def test_function_based_lengths_are_fivelinks(paths):
    """The expressions OpenSim reads, evaluated independently (numpy): fivelink's lengths [m]
    and, by central differences, moment arms, at random postures; exact (to rounding) for
    the A, E and W blocks, to the fits' error for B and F."""
    from fivelink.export.lepton import length_expression
    from fivelink.paths import moment_arms_batch

    exp = export_osim(paths)
    skel = paths.thumb.skeleton
    qs = np.random.default_rng(3).uniform(skel.lower, skel.upper, (100, 5))
    lengths, arms = moment_arms_batch(paths, qs)
    for name in exp.function_muscles:
        i = paths.names.index(name)
        t = paths.tendons[i]
        text, used, how = length_expression(paths.thumb, t, exp.fits[name])
        assert {k for k, h in how.items() if h == "polynomial"} == set(exp.fits[name])
        assert [b.kind for k, b in enumerate(t.blocks) if how[k] == "exact"] == [
            b.kind for b in t.blocks if b.kind in "AEW"
        ]
        values = {n: qs[:, j] for j, n in enumerate(JOINT_NAMES)}
        err_mm = np.abs(evaluate(text, values) - lengths[:, i]).max() * 1e3
        assert err_mm <= 1e-4, (name, err_mm)
        h = 1e-6
        for j in used:
            up, down = dict(values), dict(values)
            up[JOINT_NAMES[j]] = qs[:, j] + h
            down[JOINT_NAMES[j]] = qs[:, j] - h
            arm = -(evaluate(text, up) - evaluate(text, down)) / (2 * h)
            err = np.abs(arm - arms[:, i, j]).max() * 1e3
            assert err <= exp.arm_error_mm(name) + 1e-5, (name, j, err)
        # the W block alone, wrapped in some postures and straight in others, exactly
        k = next(k for k, b in enumerate(t.blocks) if b.kind == "W") if "W" in t.pattern else None
        if k is not None:
            from fivelink.export.lepton import exact_block
            from fivelink.export.strands import single_block
            from fivelink.paths import compile_paths

            head, defs = exact_block(paths.thumb, t, k, "w")
            one, _ = moment_arms_batch(compile_paths(paths.thumb, [single_block(t, k)]), qs)
            got = evaluate("; ".join([head, *defs[::-1]]), values)
            np.testing.assert_allclose(got, one[:, 0], rtol=0, atol=1e-15)


def test_muscles_are_consistent_with_the_paths(paths):
    """Rigid tendon, maximal force from the capacity set, fibres at optimal length at the
    middle of each path's length range, the published tendon slack length kept where the
    constant it needs is positive; the force-length factor's operating range stays
    physiological over the joint ranges."""
    from fivelink.export.osim_muscles import architectures
    from fivelink.io.capacity import capacity_set
    from fivelink.paths import moment_arms_batch
    from fivelink.units import CM2

    exp = export_osim(paths, pcsa_set="ruhm")
    cs = capacity_set("ruhm")
    skel = paths.thumb.skeleton
    qs = np.random.default_rng(5).uniform(skel.lower, skel.upper, (2000, 5))
    lengths, _ = moment_arms_batch(paths, qs)
    arch = architectures()
    for i, t in enumerate(paths.tendons):
        m = exp.muscles[t.name]
        assert m.max_isometric_force_n == t.pcsa["ruhm"] / CM2 * cs.specific_tension
        assert m.normalized_fiber_length(m.mid_length_m) == pytest.approx(1.0, abs=1e-12)
        assert m.extra_length_m >= 0.0
        if m.lengthened:
            assert m.tendon_slack_length_m > arch[t.name].tendon_slack_length_m
        else:
            assert m.tendon_slack_length_m == arch[t.name].tendon_slack_length_m
        ln = m.normalized_fiber_length(lengths[:, i])
        assert 0.3 < ln.min() <= 1.0 <= ln.max() < 1.8, (t.name, ln.min(), ln.max())
    root = ET.fromstring(exp.xml.split("\n", 1)[1])
    for mu in root.iter("Millard2012EquilibriumMuscle"):
        assert mu.find("ignore_tendon_compliance").text == "true"
        m = exp.muscles[mu.get("name")]
        assert float(mu.find("max_isometric_force").text) == m.max_isometric_force_n
        assert float(mu.find("tendon_slack_length").text) == m.tendon_slack_length_m
    # a geometry path gets its constant as a first segment fixed in the first point's body
    apl = next(mu for mu in root.iter("Millard2012EquilibriumMuscle") if mu.get("name") == "APL")
    pts = list(apl.iter("PathPoint"))
    first = np.array([float(x) for x in pts[0].find("location").text.split()])
    second = np.array([float(x) for x in pts[1].find("location").text.split()])
    assert pts[0].find("socket_parent_frame").text == pts[1].find("socket_parent_frame").text
    assert np.linalg.norm(first - second) == pytest.approx(exp.muscles["APL"].extra_length_m)
    # path actuators carry the same maximal forces
    path = export_osim(paths, pcsa_set="ruhm", actuators="path")
    root = ET.fromstring(path.xml.split("\n", 1)[1])
    for a in root.iter("PathActuator"):
        assert float(a.find("optimal_force").text) == exp.muscles[a.get("name")].max_isometric_force_n


def test_points_mode_writes_every_muscle_as_a_geometry_path(paths):
    exp = export_osim(paths, paths="points")
    assert not exp.fits and not exp.function_muscles
    assert set(exp.approximate) == {"FPL", "EPL", "EPB"}
    assert exp.xml.count("<GeometryPath") == len(paths.names)
    root = ET.fromstring(exp.xml.split("\n", 1)[1])
    credits = root.find(".//credits").text
    assert "Function-based" not in credits and "a GeometryPath for every muscle" in credits
    # the W blocks (FPL's, EPL's) as WrapCylinders on their bone, over their own segment
    root = ET.fromstring(exp.xml.split("\n", 1)[1])
    pp = root.find(".//Body[@name='proximal_phalanx']")
    cyl = {c.get("name"): c for c in pp.iter("WrapCylinder")}
    assert set(cyl) == {"FPL_wrap4", "EPL_wrap5"}
    fpl = next(b for b in paths.tendons if b.name == "FPL").blocks[3]
    assert float(cyl["FPL_wrap4"].find("radius").text) == fpl.radius
    assert cyl["FPL_wrap4"].find("quadrant").text == "+x"
    for m in root.iter("Millard2012EquilibriumMuscle"):
        wraps = [w.find("range").text for w in m.iter("PathWrap")]
        n_points = len(list(m.iter("PathPoint")))
        if m.get("name") in ("FPL", "EPL"):
            start, end = (int(x) for x in wraps[0].split())
            assert end == start + 1 == n_points  # the last segment: p1_head -> insertion
        else:
            assert not wraps


def test_setup_files(paths, task_postures, tmp_path):
    files = write_osim_setup(paths, task_postures["key-pinch"], tmp_path)
    names = {f.name for f in files}
    assert names == {
        "coordinates.mot",
        "load.mot",
        "external_loads.xml",
        "setup_so.xml",
        "setup_jr.xml",
    }
    rows = (tmp_path / "coordinates.mot").read_text().split("endheader\n")[1].splitlines()
    assert len(rows) - 1 >= 6  # static optimization's spline filter needs six rows
    jr = ET.parse(tmp_path / "setup_jr.xml").getroot()
    assert jr.find(".//joint_names").text == "cmc_fe_joint mp_fe_joint ip_fe_joint"
    assert "results_so" in jr.find(".//forces_file").text


def test_export_command_line(tmp_path, capsys):
    out = tmp_path / "t.osim"
    assert main(["export", "osim", "-o", str(out)]) == 0
    assert out.read_text().startswith("<?xml") and "wrote" in capsys.readouterr().out
    assert main(["export", "osim", "-o", str(tmp_path / "t.txt")]) == 1
    assert "unsupported extension '.txt'" in capsys.readouterr().err
    assert main(["export", "osim", "--model", "spherical-cmc", "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert "spherical CMC" in err and err.count("\n") == 1
    assert main(["export", "osim-setup", "key-pinch", "-o", str(out)]) == 1
    assert "is a file; give a directory" in capsys.readouterr().err
    d = tmp_path / "setup"
    assert main(["export", "osim-setup", "tip-pinch", "-o", str(d)]) == 0
    assert (d / "thumb.osim").exists() and (d / "setup_so.xml").exists()


def test_bone_meshes_are_written_beside_the_model(paths, tmp_path):
    exp = export_osim(paths)
    files = exp.write(tmp_path / "thumb.osim")
    assert len(files) == 1 + len(exp.meshes) >= 4
    root = ET.parse(tmp_path / "thumb.osim").getroot()
    mc = next(b for b in root.iter("Body") if b.get("name") == "metacarpal")
    mesh_file = mc.find(".//Mesh/mesh_file").text
    stl = (tmp_path / mesh_file).read_bytes()
    n = int.from_bytes(stl[80:84], "little")
    assert n >= 1000 and len(stl) == 84 + 50 * n  # a binary STL of the bone
