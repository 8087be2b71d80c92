"""The CMC1 sliding-surface model (paper 000): Hill curves, the equilibrium start, rest
without activation, integrator agreement, determinism and the command line."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fivelink.cli import main
from fivelink.cmc import build_cmc_model, equilibrium_start, simulate
from fivelink.cmc import muscle as hill
from fivelink.cmc.sim import ramp


@pytest.fixture(scope="module")
def model():
    return build_cmc_model()


def test_hill_curves_at_their_defining_points():
    fmax, ia = 60.0, 0.25
    assert hill.active(0.0, ia, fmax, 0.7) == pytest.approx(42.0)
    assert hill.active(0.353 * ia, ia, fmax, 1.0) == pytest.approx(fmax / np.e)
    c1, c2 = hill.passive_coefficients(fmax)
    assert hill.passive(0.0, c1, c2) == pytest.approx(0.065 * fmax)
    assert hill.passive(0.3, c1, c2) == pytest.approx(0.87 * fmax)
    assert hill.strain_for_passive(hill.passive(0.12, c1, c2), c1, c2) == pytest.approx(0.12)
    # the equation as printed peaks at 1 / (1.963 - 1 / ia) - 1, far from the rest length
    ia = 0.65
    peak = 1 / (1.963 - 1 / ia) - 1
    assert hill.active_printed(peak, ia) == pytest.approx(1.0)
    assert peak > 1.0 and hill.active_printed(0.0, ia) < 1e-6


def test_model_counts_and_sources(model):
    assert len(model.ligaments) == 9 and len(model.muscles) == 11  # the paper's 9 and 11
    assert {e.group for e in model.ligaments} == {
        "sAOL",
        "dAOL",
        "UCL",
        "dIML",
        "pIML",
        "POL",
        "DRL",
    }
    assert model.muscle_groups == ("AD", "APB", "OP", "FPB", "FPL", "EPL", "EPB", "APL")
    assert model.mass == pytest.approx(0.027)
    assert all(e.source for e in model.elements)


def test_equilibrium_start_residual(model):
    start = equilibrium_start(model)
    assert start.residual_force_n < 1e-8 and start.residual_moment_nmm < 1e-8


def test_the_start_is_kept_on_disk(model, tmp_path, monkeypatch):
    """Computed once, stored with the contact grid, loaded equal; a damaged file is rebuilt;
    another model's numbers name another file."""
    import dataclasses

    from fivelink.cmc import sim

    monkeypatch.setenv("FIVELINK_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(sim, "_STARTS", {})
    path = sim.start_cache_file(model)
    assert not path.exists()
    first = equilibrium_start(model)
    assert path.is_file()
    sim._STARTS.clear()
    loaded = equilibrium_start(model)
    assert loaded is not first
    for f in ("lig_rest", "muscle_ref", "element_forces", "rotation", "position"):
        assert np.array_equal(getattr(loaded, f), getattr(first, f))
    path.write_bytes(b"damaged")
    sim._STARTS.clear()
    again = equilibrium_start(model)
    assert np.array_equal(again.position, first.position) and path.stat().st_size > 100
    other = dataclasses.replace(model, lig_k=model.lig_k * 1.01)
    assert sim.start_cache_file(other) != path


def test_without_activation_the_mc1_stays(model):
    """No activation, no motion: the start's accelerations are ~1e-11 m/s^2; what the
    integrator adds over 0.2 s stays below its own absolute tolerance (rtol x 1 mm = 5e-5 mm;
    measured 7e-6 mm, in C and in NumPy alike, on the stiff loaded saddle)."""
    sim = simulate(model, {}, t_end=0.2)
    assert np.abs(sim.origin_mm).max() < 5e-5
    assert max(np.abs(sim.flexion_deg).max(), np.abs(sim.abduction_deg).max()) < 1e-4
    assert np.abs(sim.base_moved_mm).max() < 5e-5


def test_two_integrators_and_tolerances_agree_and_runs_repeat(model):
    acts = {"EPL": ramp(0.1, 3.3)}
    a = simulate(model, acts, t_end=0.3, method="RK45")
    b = simulate(model, acts, t_end=0.3, method="Radau", rtol=1e-6)
    for key in ("flexion_deg", "abduction_deg", "pronation_deg"):
        np.testing.assert_allclose(getattr(a, key), getattr(b, key), atol=0.05)
    np.testing.assert_allclose(a.origin_mm, b.origin_mm, atol=0.02)
    again = simulate(model, acts, t_end=0.3, method="RK45")
    assert np.array_equal(again.flexion_deg, a.flexion_deg)  # deterministic
    assert abs(a.flexion_deg[-1]) > 1.0  # EPL moves the MC1


@pytest.fixture(scope="module")
def loose():
    """The what-if that dislocates: the myo-sim bones' surfaces and the tendon segments."""
    return build_cmc_model(surfaces="bones", muscle_anchor="tendon")


def test_a_dislocation_ends_the_run(loose):
    """AD alone takes the MC1 base off its seat on the loose what-if (README): the run stops
    at the first output time past the criterion, and runs on when asked to."""
    from fivelink.cmc.sim import DISLOCATED_MM

    model = loose
    s = simulate(model, {"AD": ramp(0.1, 3.3)})
    assert s.dislocated_at is not None and s.t[-1] == s.dislocated_at < 0.5
    assert s.base_moved_mm[-1] > DISLOCATED_MM and (s.base_moved_mm[:-1] <= DISLOCATED_MM).all()
    assert len(s.t[s.intact]) == len(s.t) - 1
    on = simulate(model, {"AD": ramp(0.1, 3.3)}, stop_at_dislocation=False)
    assert on.t[-1] == pytest.approx(0.5) and on.dislocated_at == s.dislocated_at
    np.testing.assert_allclose(on.flexion_deg[: len(s.t)], s.flexion_deg)  # the same run


def test_runs_on_all_cores_equal_runs_in_turn(model, monkeypatch):
    from fivelink.cmc import experiments

    jobs = [{"EPL": (0.0, 10.0, 1.0)}, {"APL": (0.0, 10.0, 1.0)}]
    monkeypatch.setenv("FIVELINK_THREADS", "2")
    both = experiments.run_all(model, jobs, t_end=0.08)
    monkeypatch.setenv("FIVELINK_THREADS", "1")
    one = experiments.run_all(model, jobs, progress=True, t_end=0.08)
    for a, b in zip(both, one, strict=True):
        assert np.array_equal(a.positions, b.positions) and a.activations == b.activations
    assert not np.array_equal(both[0].positions, both[1].positions)


def test_cmc_simulate_json_page_and_errors(capsys, tmp_path):
    assert main(["cmc", "simulate", "--t-end", "0.05", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    for key in ("t_s", "abduction_deg", "flexion_deg", "pronation_deg", "origin_mm"):
        assert key in doc
    # below the integrator's tolerance (test_without_activation_the_mc1_stays)
    assert doc["activations"] == {} and max(map(abs, doc["flexion_deg"])) < 1e-4
    assert (doc["ligament_prestrain"], doc["muscle_anchor"], doc["surfaces"]) == (
        0.0,
        "paper",
        "saddle",
    )
    page, plot = tmp_path / "cmc.html", tmp_path / "cmc.png"
    argv = ["cmc", "simulate", "--activate", "EPL=1", "--t-end", "0.15"]
    assert main([*argv, "--html", str(page), "--plot", str(plot)]) == 0
    text = page.read_text()
    assert "MeshCat.Viewer" in text and len(text.encode()) < 3_000_000 and plot.stat().st_size > 0
    out = capsys.readouterr().out
    assert out.count(f"wrote {plot}") == 1 and f"wrote {page}" in out
    # with --json, stdout is the JSON document alone (the files are still written)
    plot.unlink()
    assert main([*argv, "--plot", str(plot), "--json"]) == 0
    assert set(json.loads(capsys.readouterr().out)["activations"]) == {"EPL"}
    assert plot.stat().st_size > 0
    assert main(["cmc", "simulate", "--activate", "XYZ=1"]) == 1
    assert "unknown CMC muscle 'XYZ'" in capsys.readouterr().err
    assert main(["cmc", "simulate", "--activate", "FPL=2"]) == 1
    assert "must be 0 to 1" in capsys.readouterr().err
    assert main(["cmc", "simulate", "--activate", "FPL=1,FPL=0.5"]) == 1
    assert "FPL is given twice" in capsys.readouterr().err
    assert main(["cmc", "simulate", "--activate", "EPL=1", "--ramp-rate", "0"]) == 1
    assert "--ramp-rate must be a positive number" in capsys.readouterr().err
    assert main(["cmc", "simulate", "--activate", "EPL=1", "--ramp-start", "-1"]) == 1
    assert "--ramp-start must be a non-negative number" in capsys.readouterr().err
    # a step at 0 s moves the MC1 at once; the paper's ramp leaves it still until 0.1 s
    argv = ["cmc", "simulate", "--activate", "EPL=1", "--t-end", "0.05", "--json"]
    assert main([*argv, "--ramp-start", "0", "--ramp-rate", "1e6"]) == 0
    step = json.loads(capsys.readouterr().out)
    assert main(argv) == 0
    paper = json.loads(capsys.readouterr().out)
    assert abs(step["flexion_deg"][-1]) > 0.1 and abs(paper["flexion_deg"][-1]) < 1e-4
    assert main(["cmc", "simulate", "--t-end", "-1"]) == 1
    assert "--t-end" in capsys.readouterr().err


@pytest.fixture(scope="module")
def rom_run():
    """`fivelink cmc rom --json` and `fivelink cmc rom` from one simulation of the four
    groups (the CI budget): the second command is handed the first one's runs."""
    import contextlib
    import io

    from fivelink.cmc import experiments

    keep = experiments.rom
    cache: dict = {}

    def once(model, **kw):
        if "r" not in cache:
            cache["r"] = keep(model, **kw)
        return dict(cache["r"])  # the command pops "_sims" from its copy

    outs = []
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(experiments, "rom", once)
        for argv in (["cmc", "rom", "--json"], ["cmc", "rom"]):
            buf = io.StringIO()
            with contextlib.redirect_stdout(buf):
                assert main(argv) == 0
            outs.append(buf.getvalue())
    return json.loads(outs[0]), outs[1]


def test_cmc_rom_and_muscles_commands(capsys, rom_run):
    """The keys the issue names, the ranges as sums of their groups, and the note that sends
    a user to `cmc check` when runs dislocate."""
    doc, out = rom_run
    for key in ("flexion_deg", "extension_deg", "abduction_deg", "adduction_deg"):
        assert np.isfinite(doc[key]) and doc[key] >= 0.0
    assert doc["fe_range_deg"] == pytest.approx(doc["flexion_deg"] + doc["extension_deg"])
    assert doc["aa_range_deg"] == pytest.approx(doc["abduction_deg"] + doc["adduction_deg"])
    assert 0 < doc["simulated_s"] <= 4 * 0.5 + 1e-9 and doc["wall_s"] > 0
    assert set(doc["fixed_axes"]) == {"flexion-extension", "abduction-adduction"}
    assert "range of motion" in out and "helical axis" in out
    assert f"{doc['fe_range_deg']:.1f}" in out and f"{doc['aa_range_deg']:.1f}" in out
    assert ("cmc check" in out) == any(doc["dislocated_at_s"].values())
    # the ligaments holding each group at its end: eq. 4 (k stretch^2) with the start's rest
    # lengths; each group is held by at least one
    model = build_cmc_model()
    k = {e.name: model.lig_k[i] for i, e in enumerate(model.ligaments)}
    assert set(doc["ligaments_at_end"]) == set(model.data["rom"]["groups"])
    for group, ligs in doc["ligaments_at_end"].items():
        assert ligs and f"{group} group, held at its end by" in out
        for name, v in ligs.items():
            assert v["stretch_mm"] > 0
            assert v["force_N"] == pytest.approx(k[name] * (v["stretch_mm"] * 1e-3) ** 2, rel=1e-9)
    assert main(["cmc", "muscles", "--json"]) == 0
    muscles_doc = json.loads(capsys.readouterr().out)
    from fivelink.schemas import validate

    validate(muscles_doc, "cmc-muscles")
    validate(doc, "cmc-rom")
    rows = muscles_doc["rows"]
    assert [r["muscle"] for r in rows] == ["AD", "APB", "OP", "FPB", "FPL", "EPL", "EPB", "APL"]
    assert all(r["muscle_anchor"] == doc["muscle_anchor"] for r in rows)
    lost = sum(r["dislocated_at_s"] is not None for r in rows)
    assert lost == 0 or all(r["dislocated_at_s"] < 0.5 for r in rows if r["dislocated_at_s"])


def test_fixed_axis_errors_and_fit_closed_forms():
    """A centre turned about a known axis: a rotation about that axis reproduces it (error 0),
    an axis shifted by d across it errs by 2 d sin(theta / 2), and the fit recovers the true
    axis from a tilted, shifted guess."""
    from types import SimpleNamespace

    from scipy.spatial.transform import Rotation

    from fivelink.cmc.experiments import _axis_errors, _best_axis
    from fivelink.cmc.sim import MM

    u = np.array([0.3, 0.2, 0.93])
    u /= np.linalg.norm(u)
    c = np.array([2.0, 20.0, -1.0]) * MM
    p0 = np.array([0.0, 0.0, 0.0])
    th = np.radians(np.linspace(0.0, 40.0, 9))
    rots = np.array([Rotation.from_rotvec(t * u).as_matrix() for t in th])
    pos = np.array([c + r @ (p0 - c) for r in rots])
    run = SimpleNamespace(rotations=rots, positions=pos, t=th)
    path = [(run, k) for k in range(len(th))]
    assert np.abs(_axis_errors(path, u, c)).max() < 1e-9
    w = np.cross(u, [1.0, 0.0, 0.0])
    w /= np.linalg.norm(w)
    d = 3.0  # mm across the axis
    np.testing.assert_allclose(
        _axis_errors(path, u, c + d * MM * w), 2 * d * np.sin(th / 2), atol=1e-9
    )
    tilted = u + 0.1 * w
    fu, fc = _best_axis(path, tilted / np.linalg.norm(tilted), c + 2.0 * MM * w)
    assert abs(float(fu @ u)) > 1 - 1e-6
    assert np.abs(_axis_errors(path, fu, fc)).max() < 1e-4  # [mm]


def _loop_errors(path, u, point):
    """The fixed-axis errors as fivelink computed them before vectorising: one SciPy
    Rotation call per sample."""
    from scipy.spatial.transform import Rotation

    from fivelink.cmc.sim import MM

    out = []
    for s, k in path:
        rel = s.rotations[k] @ s.rotations[0].T
        th = float(Rotation.from_matrix(rel).as_rotvec() @ u)
        rr = Rotation.from_rotvec(th * u).as_matrix()
        pred = point + rr @ (s.positions[0] - point)
        out.append(np.linalg.norm(pred - s.positions[k]) / MM)
    return np.array(out)


def test_vectorised_fixed_axis_fit_equals_the_loop_on_a_recorded_path(model):
    """A simulated path (EPL, then APL, stepped on): the vectorised errors equal the loop's
    to 1e-12 mm for any axis, and the fit on them equals the fit on the loop's."""
    from scipy.optimize import least_squares

    from fivelink.cmc.experiments import _axis_errors, _best_axis
    from fivelink.cmc.sim import MM

    runs = [simulate(model, {m: ramp(0.0, 1e3)}, t_end=0.04, n_out=21) for m in ("EPL", "APL")]
    path = [(s, k) for s in runs for k in range(len(s.t))]
    u0 = np.array([0.2, 0.1, 0.97])
    u0 /= np.linalg.norm(u0)
    c0 = model.com_ref + np.array([0.0, 30.0, 0.0]) * MM
    for u, c in ((u0, c0), (np.array([1.0, 0.0, 0.0]), model.com_ref)):
        loop = _loop_errors(path, u, c)
        assert loop.max() > 0.01  # the path moves off these axes
        np.testing.assert_allclose(_axis_errors(path, u, c), loop, rtol=0, atol=1e-12)
    fu, fc = _best_axis(path, u0, c0)
    e1 = np.cross(u0, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u0, e1)

    def axis(x):
        d = u0 + x[0] * e1 + x[1] * e2
        return d / np.linalg.norm(d), c0 + (x[2] * e1 + x[3] * e2) * MM

    ref = least_squares(
        lambda x: _loop_errors(path, *axis(x)), np.zeros(4), x_scale=[0.1, 0.1, 1, 1]
    )
    lu, lc = axis(ref.x)
    np.testing.assert_allclose(fu, lu, atol=1e-7)
    np.testing.assert_allclose(fc, lc, atol=1e-7 * MM)
