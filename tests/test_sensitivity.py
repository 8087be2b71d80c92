"""Monte Carlo sensitivity: nominal equality, reproducibility, saved samples re-solved, the
criterion's scale invariance, Sobol indices against the Ishigami closed form, the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

import fivelink as fl
from fivelink.cli import main
from fivelink.sensitivity import (
    default_spreads,
    load_saved,
    parse_vary,
    run_sensitivity,
    save,
    summarize,
)
from fivelink.sensitivity.stats import converged_at, sobol


@pytest.fixture(scope="module")
def spreads(tendons):
    return default_spreads(tuple(tendons))


def test_vary_none_gives_the_nominal_solution_everywhere(paths, task_postures, spreads):
    posture = task_postures["key-pinch"]
    res = run_sensitivity(
        [("intact", paths)], posture, parse_vary("none", spreads), samples=300, progress=False
    )
    nominal = fl.run_posture(paths, posture)
    expected = np.array([nominal.forces()[m] for m in paths.names])
    assert res.runs[0].forces_N.shape == (300, len(paths.names))
    np.testing.assert_allclose(res.runs[0].forces_N, np.tile(expected, (300, 1)), atol=1e-9, rtol=0)
    doc = summarize(res)
    assert doc["infeasible_share"] == 0 and doc["groups"] == []


def test_same_seed_same_numbers_other_seed_other_numbers(paths, task_postures, spreads):
    posture = task_postures["tip-pinch"]
    a = run_sensitivity([("intact", paths)], posture, spreads, samples=2000, seed=3, progress=False)
    b = run_sensitivity([("intact", paths)], posture, spreads, samples=2000, seed=3, progress=False)
    c = run_sensitivity([("intact", paths)], posture, spreads, samples=2000, seed=4, progress=False)
    assert a.sobol and np.array_equal(a.runs[0].forces_N, b.runs[0].forces_N)
    assert np.array_equal(a.runs[0].reaction_forces_N, b.runs[0].reaction_forces_N, equal_nan=True)
    assert json.dumps(summarize(a), sort_keys=True) == json.dumps(summarize(b), sort_keys=True)
    assert not np.array_equal(a.runs[0].forces_N, c.runs[0].forces_N)


def test_a_saved_sample_re_solved_alone_gives_its_saved_outputs(
    paths, task_postures, spreads, tmp_path
):
    posture = task_postures["key-pinch"]
    res = run_sensitivity(
        [("intact", paths)], posture, spreads, samples=700, seed=1, progress=False
    )
    file = save(res, summarize(res), str(tmp_path / "s.nc"))
    cols = load_saved(str(file))["columns"]
    n_par = paths.engine.layout.n_params
    checked = 0
    for k in np.flatnonzero(cols["status"] == 0)[:15]:
        q = np.array([cols[f"q{j}_rad"][k] for j in range(5)])
        p = np.array([cols[f"p{i}_m"][k] for i in range(n_par)])
        area = np.array([cols[f"pcsa_{m}_m2"][k] for m in paths.names])
        one = fl.posture_solver(
            paths, posture=posture, geometry=p[None], pcsa=area[None], allow_out_of_range=True
        )
        again = one.batch(q[None], 10.0)
        np.testing.assert_allclose(
            again.forces_N[0], [cols[f"force_{m}_N"][k] for m in paths.names], atol=1e-9
        )
        np.testing.assert_allclose(
            again.reaction_forces_N[0, 0], [cols[f"cmc_force_{a}_N"][k] for a in "xyz"], atol=1e-9
        )
        checked += 1
    assert checked == 15


def test_scaling_every_pcsa_leaves_the_forces_unchanged(paths, task_postures):
    posture = task_postures["screwdriver"]
    rng = np.random.default_rng(0)
    q = rng.uniform(paths.thumb.skeleton.lower, paths.thumb.skeleton.upper, (200, 5))
    base = np.array([t.pcsa["jacobson-lieber"] for t in paths.tendons])
    a = fl.solve_batch(paths, q, posture=posture, pcsa=np.tile(base, (200, 1)))
    b = fl.solve_batch(paths, q, posture=posture, pcsa=np.tile(3.7 * base, (200, 1)))
    assert np.array_equal(a.ok, b.ok) and a.ok.sum() > 50
    np.testing.assert_allclose(
        a.forces_N[a.ok], b.forces_N[b.ok], atol=1e-9 * max(1, a.forces_N.max() / 100)
    )


def test_sobol_indices_of_the_ishigami_function_match_the_closed_form():
    """Ishigami f = sin x1 + a sin^2 x2 + b x3^4 sin x1, x_i ~ U(-pi, pi), a = 7, b = 0.1:
    V = a^2/8 + b pi^4/5 + b^2 pi^8/18 + 1/2, V1 = (1 + b pi^4/5)^2 / 2, V2 = a^2/8,
    V13 = 8 b^2 pi^8/225; S1 = V1/V, S2 = V2/V, S3 = 0, ST1 = (V1 + V13)/V, ST3 = V13/V."""
    a_, b_, n = 7.0, 0.1, 200_000
    rng = np.random.default_rng(0)

    def f(x):
        return np.sin(x[:, 0]) + a_ * np.sin(x[:, 1]) ** 2 + b_ * x[:, 2] ** 4 * np.sin(x[:, 0])

    A, B = rng.uniform(-np.pi, np.pi, (n, 3)), rng.uniform(-np.pi, np.pi, (n, 3))  # noqa: N806
    fab = []
    for i in range(3):
        ab = A.copy()
        ab[:, i] = B[:, i]
        fab.append(f(ab))
    est = sobol(f(A), f(B), fab)
    pi = np.pi
    v = a_**2 / 8 + b_ * pi**4 / 5 + b_**2 * pi**8 / 18 + 0.5
    v1, v2, v13 = (1 + b_ * pi**4 / 5) ** 2 / 2, a_**2 / 8, 8 * b_**2 * pi**8 / 225
    exact = [(v1 / v, (v1 + v13) / v), (v2 / v, v2 / v), (0.0, v13 / v)]
    for (s, st), (es, est_t) in zip(est, exact, strict=True):
        assert s == pytest.approx(es, abs=0.02) and st == pytest.approx(est_t, abs=0.02)


def test_convergence_line():
    rng = np.random.default_rng(2)
    n = converged_at(rng.normal(10.0, 1.0, 20000))
    assert n is not None and n < 20000
    assert converged_at(np.cumsum(np.ones(500))) is None  # a drifting mean never settles


def test_cli_json_and_what_if(capsys):
    code = main(["sensitivity", "key-pinch", "--samples", "1400", "--seed", "2", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 0 and doc["samples"] == 1400 // 7 * 7 and doc["seed"] == 2
    assert {"q05", "q50", "q95", "mean", "cov"} <= set(doc["outputs"]["muscles"]["FPL"])
    assert set(doc["outputs"]["reactions"]["cmc"]) == {
        "force_N",
        "compression_N",
        "shear_N",
        "moment_Nmm",
    }
    assert set(doc["indices"]["reactions/cmc/force_N"]) == set(doc["groups"])
    assert 0 <= doc["infeasible_share"] <= 1 and "sources" in doc["vary"]
    code = main(["sensitivity", "tip-pinch", "--samples", "700", "--palsy", "low-median",
                 "--transfer", "opponensplasty-fds4", "--json"])  # fmt: skip
    doc = json.loads(capsys.readouterr().out)
    repaired = doc["scenarios"]["low-median palsy + opponensplasty-fds4"]
    assert code == 0 and "restoration_share" in repaired and "cost_ratio" in repaired
    assert main(["sensitivity", "key-pinch", "--vary", "axes=2cm"]) == 1
    assert "expected a value in mm" in capsys.readouterr().err


def test_saved_file_opens_in_xarray(paths, task_postures, spreads, tmp_path):
    xr = pytest.importorskip("xarray")
    res = run_sensitivity(
        [("intact", paths)], task_postures["key-pinch"], spreads, samples=300, progress=False
    )
    doc = summarize(res)
    for name in ("s.nc", "s.zarr"):  # the labelled layout of `fivelink study run`
        file = save(res, doc, str(tmp_path / name))
        ds = (xr.open_dataset(file, engine="scipy") if name.endswith(".nc")
              else xr.open_zarr(file)).load()  # fmt: skip
        assert ds.sizes["sample"] == len(res.design) and ds.attrs["seed"] == 0
        assert ds.force.dims == ("sample", "scenario", "muscle") and ds.force.attrs["units"] == "N"
        assert ds.reaction_moment.attrs["units"] == "N mm"
        assert list(ds.scenario.values) == ["intact"] and "FPL" in list(ds.muscle.values)
        assert ds.status.attrs["flag_meanings"].split()[:2] == ["not_computed", "solved"]
        assert ds.design.attrs["flag_meanings"].split()[:2] == ["A", "B"]
        assert json.loads(ds.attrs["summary_json"])["samples"] == len(res.design)
        np.testing.assert_array_equal(ds.force.values[:, 0, 0], res.runs[0].forces_N[:, 0])
    assert load_saved(str(tmp_path / "s.zarr"))["columns"]["force_FPL_N"].tobytes() == (
        load_saved(str(tmp_path / "s.nc"))["columns"]["force_FPL_N"].tobytes()
    )


def test_ctrl_c_keeps_a_consistent_partial_design(paths, task_postures, spreads):
    calls = []

    def stop_after_first(done, total):
        calls.append(done)
        if len(calls) == 9:  # one whole group of 7 blocks (A, B, 5 x AB_i) and 2 more
            raise KeyboardInterrupt

    res = run_sensitivity([("intact", paths)], task_postures["key-pinch"], spreads,
                          samples=7 * 5000, progress=False, on_chunk=stop_after_first)  # fmt: skip
    assert res.interrupted and 0 < len(res.design) < 7 * 5000
    counts = np.bincount(res.design)
    assert len(set(counts.tolist())) == 1  # A, B and every AB_i have the same rows
    assert summarize(res)["interrupted"] is True


def test_vary_names_each_group_once_and_axes_mm_keeps_the_direction_spread(spreads):
    from fivelink.exceptions import InvalidValue

    with pytest.raises(InvalidValue, match="axes is given twice"):
        parse_vary("axes=0mm/0deg,axes=3mm", spreads)
    mm_only = parse_vary("axes=3mm", spreads)
    assert mm_only.axis_position_mm == 3.0
    assert mm_only.axis_direction_deg == spreads.axis_direction_deg
    assert any(v > 0 for v in spreads.axis_direction_deg.values())
    both = parse_vary("axes=3mm/2deg", spreads)
    assert set(both.axis_direction_deg.values()) == {2.0}
    off = parse_vary("axes=0", spreads)
    assert off.axis_position_mm == 0 and set(off.axis_direction_deg.values()) == {0.0}


def test_a_truncated_saved_file_is_one_error_line_and_nulls_read_back_as_nan(
    paths, task_postures, spreads, tmp_path, capsys
):
    from fivelink.exceptions import DataFileError

    res = run_sensitivity(
        [("intact", paths)], task_postures["key-pinch"], spreads, samples=5, progress=False
    )
    doc = summarize(res)
    doc["a_negative_zero"] = -0.0  # the project's strict JSON (fivelink.jsonout): no -0.0
    file = save(res, doc, str(tmp_path / "s.nc"))
    back = load_saved(str(file))["summary"]
    nans = [k for k, v in _leaves(doc) if isinstance(v, float) and np.isnan(v)]
    assert nans  # e.g. the statistics five samples do not define
    assert all(np.isnan(v) for k, v in _leaves(back) if k in set(nans))
    assert np.copysign(1.0, back["a_negative_zero"]) == 1.0
    data = file.read_bytes()
    for n in (100, len(data) // 2, len(data) - 8):
        cut = tmp_path / f"cut{n}.nc"
        cut.write_bytes(data[:n])
        with pytest.raises(DataFileError, match="not a whole fivelink sensitivity file"):
            load_saved(str(cut))
        assert main(["plot", "sensitivity", str(cut), "-o", str(tmp_path / "p.png")]) == 1
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and str(cut) in err
    assert not (tmp_path / "p.png").exists()


def _leaves(doc, prefix=""):
    for k, v in doc.items():
        if isinstance(v, dict):
            yield from _leaves(v, f"{prefix}{k}/")
        else:
            yield f"{prefix}{k}", v
