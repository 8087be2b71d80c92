"""The OpenSim export without OpenSim: the polynomial convention, the fit, the XML's
structure, the setup files and the command-line errors (tests/opensim runs OpenSim on it)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from fivelink.cli import main
from fivelink.export import export_osim, write_osim_setup
from fivelink.export.polyfit import basis, basis_gradient, exponents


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
    assert {a.get("name") for a in model.iter("PathActuator")} == set(paths.names)
    assert len(list(model.iter("CoordinateActuator"))) == 5
    # straight muscles are path points, the others fitted, with their errors reported
    assert set(exp.fits) == {"FPL", "EPL", "EPB"}
    assert set(exp.path_point_muscles) == set(paths.names) - set(exp.fits)
    for name, f in exp.fits.items():
        assert f.length_rms_mm < 0.01 and f.arm_max_mm < 0.2, name
        assert name in model.find("credits").text
    # the fit reproduces fivelink's moment arms at the task postures to its reported error
    from fivelink.paths import lengths_and_moment_arms

    q = np.radians([30.0, -5.0, 20.0, 0.0, 20.0])
    _, arms = lengths_and_moment_arms(paths, q)
    f = exp.fits["EPB"]
    np.testing.assert_allclose(
        f.moment_arms(q[None])[0],
        arms[paths.names.index("EPB"), list(f.coordinates)],
        atol=f.arm_max_mm * 1e-3,
    )


def test_points_mode_writes_every_muscle_as_a_geometry_path(paths):
    exp = export_osim(paths, paths="points")
    assert not exp.fits and set(exp.approximate) == {"FPL", "EPL", "EPB"}
    assert exp.xml.count("<GeometryPath") == len(paths.names)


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
