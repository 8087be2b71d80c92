"""The fast kernel: its forces against the cvxpy + OSQP path, KKT checked here from R and tau,
the batch, single-call and rich paths against each other, the compile cache, and the
interpreted fallback."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zlib

import numpy as np
import pytest

import fivelink as fl
from fivelink.batch import INFEASIBLE, SOLVED, posture_solver, solve_batch
from fivelink.exceptions import InfeasibleLoad, InvalidValue, SolverFailed
from fivelink.kernel import build
from fivelink.kernel.layout import make_layout
from fivelink.kernel.qp import NOT_CONVERGED
from fivelink.problem import build_problem
from fivelink.solvers import solve
from fivelink.spec import SURFACE_NAMES

from .conftest import random_q

#: Samples per case of the agreement test (4 cases: 10,000 in all).
N_AGREE = 2500


def _random_case(paths, rng, n):
    skel = paths.thumb.skeleton
    q = random_q(skel, rng, n)
    loads = 10.0 ** rng.uniform(-1, 3, n)  # 0.1 to 1000 N
    return q, loads


def _reference(paths, posture, q, load, **kw):
    """The cvxpy + OSQP path (Clarabel, then IPOPT, if OSQP fails): (problem, forces), forces
    None when infeasible, "failed" when every general backend fails (a known defect of the
    general backends at some loads; the kernel's answer is then checked by KKT alone)."""
    problem = build_problem(paths, posture, q=q, load_n=load, **kw)
    for solver in ("osqp", "clarabel", "ipopt"):
        try:
            return problem, solve(problem, solver).forces
        except InfeasibleLoad:
            return problem, None
        except SolverFailed:
            continue
    return problem, "failed"


def _kkt_from_r_and_tau(problem, forces):
    """The test's own check: R f + tau = 0, bounds, and multipliers that satisfy
    stationarity on the free muscles and have the right signs on the bounded ones."""
    sc = problem.scaled()
    R, d, h, ub = sc.R, -problem.tau * 1e3, sc.h, sc.ub  # noqa: N806 (mm, N·mm)
    moments = float(np.max(np.abs(R) @ np.abs(forces) + np.abs(d)))
    assert np.max(np.abs(R @ forces - d)) <= 1e-9 * max(1.0, moments / 1e3)
    assert np.all(forces >= 0) and np.all(forces <= ub)
    scale = max(float(np.max(2 * h * forces)), 1e-300)
    free = (forces > 1e-9 * max(1.0, forces.max())) & (forces < ub * (1 - 1e-12))
    lam = np.linalg.lstsq(R[:, free].T, 2 * h[free] * forces[free], rcond=None)[0]
    s = R.T @ lam
    assert np.max(np.abs(2 * h[free] * forces[free] - s[free]), initial=0) <= 1e-7 * scale
    lower = ~free & (forces <= ub * 0.5)
    assert np.all(s[lower] <= 1e-7 * scale)  # mu = -s >= 0 at the lower bound
    upper = ~free & ~lower
    assert np.all(s[upper] - 2 * h[upper] * forces[upper] >= -1e-7 * scale)


@pytest.mark.parametrize(
    ("case", "kw"),
    [
        ("default", {}),
        ("sigma-max", {"sigma_max": 35.4}),
        ("without", {"without": ("APL", "OPP")}),
        ("spherical-cmc", {}),
    ],
)
def test_kernel_equals_cvxpy_osqp_on_random_postures_and_loads(
    case, kw, paths, sph_paths, task_postures
):
    pm = sph_paths if case == "spherical-cmc" else paths
    rng = np.random.default_rng(zlib.crc32(case.encode()))
    posture = task_postures[["key-pinch", "tip-pinch", "screwdriver", "wide-grasp"][len(case) % 4]]
    q, loads = _random_case(pm, rng, N_AGREE)
    res = solve_batch(pm, q, load_n=loads, posture=posture, **kw)
    assert set(np.unique(res.status)) <= {SOLVED, INFEASIBLE, NOT_CONVERGED}
    solved = infeasible = failed = 0
    for k in range(N_AGREE):
        problem, ref = _reference(pm, posture, q[k], loads[k], **kw)
        kept = [pm.names.index(n) for n in problem.muscles]
        if res.status[k] == NOT_CONVERGED:
            # said, not hidden: only where the general backends fail too (balances that
            # need forces of the order of 10^5 N)
            assert isinstance(ref, str), f"sample {k}: not converged, but a backend solved it"
            failed += 1
            continue
        if isinstance(ref, str):
            assert res.status[k] == SOLVED
            _kkt_from_r_and_tau(problem, res.forces_N[k][kept])
            failed += 1
            continue
        if ref is None:
            assert res.status[k] == INFEASIBLE, f"sample {k}: kernel solved an infeasible load"
            infeasible += 1
            continue
        assert res.status[k] == SOLVED, f"sample {k}: {res.reason(k)} but OSQP solved it"
        full = np.zeros(len(pm.names))
        full[[pm.names.index(n) for n in problem.muscles]] = ref
        # 1e-9 N; for solutions with forces above 100 N (random postures reach 10^5 N at
        # 1000 N loads) 1e-11 of the largest force: double precision cannot resolve 1e-9 N
        # in 10^5 N (two exact solvers' round-off differs by ~1e-12 relative there)
        tol = 1e-9 * max(1.0, float(full.max()) / 100.0)
        np.testing.assert_allclose(res.forces_N[k], full, atol=tol, rtol=0)
        _kkt_from_r_and_tau(problem, res.forces_N[k][kept])
        solved += 1
    assert solved > N_AGREE // 5  # the solved verdict was exercised, and the infeasible one
    # wherever random postures reach it (the default model balances every random sample
    # since the first-compartment correction; the capped and reduced models do not)
    assert infeasible > 0 or case == "default"
    assert failed < N_AGREE // 100  # the general backends fail rarely (the known defect)


def test_single_call_batch_and_rich_path_agree(paths, task_postures):
    for name, posture in task_postures.items():
        rich = fl.run_posture(paths, posture, load_n=12.0)
        one = posture_solver(paths, posture=posture)(posture.q, 12.0)
        many = solve_batch(paths, np.tile(posture.q, (3, 1)), load_n=12.0, posture=posture)
        assert one.ok and many.ok.all(), name
        full = np.array([rich.forces()[n] for n in paths.names])
        np.testing.assert_allclose(one.forces_N, full, atol=1e-9, rtol=0)
        np.testing.assert_allclose(many.forces_N, np.tile(full, (3, 1)), atol=1e-9, rtol=0)
        for s, surf in enumerate(SURFACE_NAMES):
            r = rich.reactions[surf]
            np.testing.assert_allclose(one.reaction_forces_N[s], r.force, atol=1e-9)
            np.testing.assert_allclose(one.reaction_moments_Nmm[s], r.moment * 1e3, atol=1e-8)


def test_batch_flags_bad_samples_with_reasons(paths, task_postures):
    posture = task_postures["key-pinch"]
    q = np.tile(posture.q, (4, 1))
    q[1, 0] = np.nan
    q[2, 4] = np.radians(170.0)  # outside the IP range
    res = solve_batch(paths, q, posture=posture)
    assert res.ok.tolist() == [True, False, False, True]
    assert "non-finite" in res.reason(1) and "outside its range" in res.reason(2)
    assert np.all(np.isnan(res.reaction_forces_N[1])) and np.all(res.forces_N[1] == 0)
    counts = res.counts()
    assert sum(counts.values()) == 4


def test_per_sample_geometry_and_pcsa(paths, task_postures):
    posture = task_postures["tip-pinch"]
    p0 = paths.geometry(posture.load)
    lay = paths.engine.layout
    n = 3
    geom = np.tile(p0, (n, 1))
    # move the CMC ab-adduction axis point 2 mm volar in sample 1 (as whatif.perturb_axis)
    geom[1, 6 : 6 + 3] += np.array([2e-3, 0, 0])
    pcsa = np.tile([t.pcsa[fl.PCSA_SETS[0]] for t in paths.tendons], (n, 1))  # the default set
    pcsa[2] *= 2.0  # doubling every PCSA leaves the stress optimum's forces unchanged
    res = solve_batch(paths, np.tile(posture.q, (n, 1)), posture=posture, geometry=geom, pcsa=pcsa)
    assert res.ok.all() and lay.n_params == p0.size
    moved = fl.whatif.perturb_axis(paths.thumb.skeleton, "cmc_aa", offset_mm=2.0, toward="volar")
    pm2 = fl.compile_paths(fl.build_thumb_model(moved), paths.tendons)
    ref = fl.run_posture(pm2, posture)
    np.testing.assert_allclose(res.forces_N[1], [ref.forces()[m] for m in paths.names], atol=1e-9)
    np.testing.assert_allclose(res.forces_N[2], res.forces_N[0], atol=1e-9)
    assert np.abs(res.forces_N[1] - res.forces_N[0]).max() > 1e-3


def test_changed_structure_changes_the_key_and_geometry_does_not(thumb, tendons, skeleton):
    lay = make_layout(thumb, tendons)
    key = lay.key(tendons)
    moved = fl.whatif.perturb_axis(skeleton, "mp_fe", offset_mm=3.0, tilt_deg=4.0)
    assert make_layout(fl.build_thumb_model(moved), tendons).key(tendons) == key
    fewer = tendons[:-1]
    assert make_layout(thumb, fewer).key(fewer) != key
    sph = fl.build_thumb_model(fl.load_skeleton("spherical-cmc"))
    assert make_layout(sph, tendons).key(tendons) != key
    assert build.library_key(key, "gcc") != build.library_key(
        make_layout(thumb, fewer).key(fewer), "gcc"
    )


def _run(code: str, env: dict) -> dict:
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env={**os.environ, **env}
    )
    assert proc.returncode == 0, proc.stderr
    return {"out": json.loads(proc.stdout.strip().splitlines()[-1]), "err": proc.stderr}


_PROBE = """
import json, numpy as np, fivelink as fl
pm = fl.compile_paths(fl.build_thumb_model(fl.load_skeleton()), fl.load_tendons())
post = fl.load_posture("screwdriver")
rng = np.random.default_rng(5)
q = rng.uniform(pm.thumb.skeleton.lower, pm.thumb.skeleton.upper, (40, 5))
r = fl.solve_batch(pm, q, posture=post, load_n=20.0)
print(json.dumps({"compiled": r.compiled, "forces": r.forces_N.tolist(), "status": r.status.tolist(),
                  "rf": np.nan_to_num(r.reaction_forces_N).tolist()}))
"""


@pytest.mark.skipif(build.compiler() is None, reason="no C compiler")
def test_compile_cache_rebuilds_a_corrupted_library_and_the_fallback_agrees(tmp_path):
    env = {"FIVELINK_CACHE_DIR": str(tmp_path)}
    first = _run(_PROBE, env)["out"]
    assert first["compiled"]
    libs = sorted(tmp_path.glob("fl_*.so"))
    assert len(libs) == 1 and libs[0].with_suffix(".sha256").is_file()
    stamp = libs[0].stat().st_mtime_ns
    again = _run(_PROBE, env)["out"]  # a warm cache: loaded, not rebuilt
    assert libs[0].stat().st_mtime_ns == stamp and again == first
    libs[0].write_bytes(b"\x7fELF corrupted")
    rebuilt = _run(_PROBE, env)["out"]
    assert rebuilt == first and libs[0].stat().st_size > 1000  # rebuilt, not loaded
    slow = _run(_PROBE, {**env, "FIVELINK_NO_COMPILE": "1"})
    assert not slow["out"]["compiled"] and "no C compiler" in slow["err"]
    assert slow["out"]["status"] == first["status"]
    np.testing.assert_allclose(slow["out"]["forces"], first["forces"], atol=1e-10, rtol=0)
    np.testing.assert_allclose(slow["out"]["rf"], first["rf"], atol=1e-10, rtol=0)


def test_kernel_moment_arms_equal_automatic_differentiation(thumb, sph_thumb, tendons):
    """The kernel's chain rule through the nodes equals CasADi AD through the kinematics."""
    from fivelink.kernel.layout import pack_geometry
    from fivelink.kernel.symbolic import build_function

    rng = np.random.default_rng(11)
    for t in (thumb, sph_thumb):
        lay = make_layout(t, tendons)
        fast, ad = build_function(lay, tendons), build_function(lay, tendons, ad=True)
        p = pack_geometry(t, tendons, fl.load_posture("key-pinch").load)
        for q in random_q(t.skeleton, rng, 25):
            a, b = np.asarray(fast(q, p)).ravel(), np.asarray(ad(q, p)).ravel()
            np.testing.assert_allclose(a, b, atol=1e-13, rtol=0)


def test_cold_solve_imports_no_heavy_backend(tmp_path):
    code = (
        "import sys, io, contextlib\n"
        "from fivelink.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    assert main(['solve', 'key-pinch']) == 0 and main(['report']) == 0\n"
        "heavy = ('cvxpy', 'scipy.optimize', 'scipy.linalg', 'matplotlib', 'pinocchio', 'casadi')\n"
        "import json; print(json.dumps(sorted(m for m in heavy if m in sys.modules)))\n"
    )
    if build.compiler() is None:
        pytest.skip("the interpreted fallback needs CasADi")
    _run(code, {})  # warm the default cache
    assert _run(code, {})["out"] == []


def test_one_posture_solver_called_from_four_threads_gives_the_single_thread_forces(
    paths, task_postures
):
    """The single call's buffers are per thread (the C call releases the GIL)."""
    from concurrent.futures import ThreadPoolExecutor

    solver = posture_solver(paths, posture=task_postures["key-pinch"])
    rng = np.random.default_rng(29)
    n = 2000
    q, loads = random_q(paths.thumb.skeleton, rng, n), rng.uniform(1.0, 50.0, n)
    ref = [solver(q[k], loads[k]) for k in range(n)]
    assert sum(r.ok for r in ref) > n // 2

    def work(first: int) -> list:
        return [(k, solver(q[k], loads[k])) for k in range(first, n, 4)]

    with ThreadPoolExecutor(4) as pool:
        parts = list(pool.map(work, range(4)))
    for part in parts:
        for k, r in part:
            assert r.status == ref[k].status
            np.testing.assert_array_equal(r.forces_N, ref[k].forces_N)
            np.testing.assert_array_equal(r.reaction_forces_N, ref[k].reaction_forces_N)


@pytest.mark.parametrize("threads", [-1, 0, 1.5, True, "2", None])
def test_thread_counts_are_whole_numbers_of_at_least_one(paths, task_postures, threads):
    posture = task_postures["tip-pinch"]
    if threads is None:
        assert solve_batch(paths, posture.q[None], posture=posture, threads=threads).ok.all()
        return
    with pytest.raises(InvalidValue, match="whole number of threads >= 1"):
        solve_batch(paths, posture.q[None], posture=posture, threads=threads)


def test_too_many_threads_are_capped_at_the_cores_and_the_environment_is_checked(
    paths, task_postures, monkeypatch
):
    from fivelink.kernel.engine import available_cores, check_threads, default_threads

    posture = task_postures["tip-pinch"]
    q = np.tile(posture.q, (8, 1))
    one = solve_batch(paths, q, posture=posture, threads=1)
    many = solve_batch(paths, q, posture=posture, threads=100_000)
    np.testing.assert_array_equal(one.forces_N, many.forces_N)
    assert check_threads(100_000) == available_cores()
    monkeypatch.setenv("FIVELINK_THREADS", "100000")
    assert default_threads() == available_cores()
    assert solve_batch(paths, q, posture=posture).ok.all()
    for bad in ("abc", "0", "-2", "1.5"):
        monkeypatch.setenv("FIVELINK_THREADS", bad)
        with pytest.raises(InvalidValue, match="FIVELINK_THREADS must be a whole number"):
            solve_batch(paths, q, posture=posture)


@pytest.mark.parametrize("scale", [-1.0, float("inf"), 0.0, float("nan"), 1.5, "x"])
def test_a_pcsa_scale_outside_0_1_is_one_error_in_both_paths(paths, task_postures, scale):
    posture = task_postures["key-pinch"]
    with pytest.raises(InvalidValue, match=r"PCSA scale of FPB must be a kept fraction in \(0, 1\]"):
        build_problem(paths, posture, pcsa_scale={"FPB": scale})
    with pytest.raises(InvalidValue, match=r"PCSA scale of FPB must be a kept fraction in \(0, 1\]"):
        posture_solver(paths, posture=posture, pcsa_scale={"FPB": scale})


def test_the_single_solver_checks_its_load_and_posture_as_the_batch_does(paths, task_postures):
    posture = task_postures["key-pinch"]
    solver = posture_solver(paths, posture=posture)
    for bad_load in (1e12, -1.0, float("nan")):
        with pytest.raises(InvalidValue, match="load"):
            solver(posture.q, bad_load)
        with pytest.raises(InvalidValue, match="load"):
            solve_batch(paths, posture.q[None], posture=posture, load_n=bad_load)
    with pytest.raises(InvalidValue, match=r"load"):
        solver.batch(np.tile(posture.q, (2, 1)), np.array([10.0, 1e12]))
    with pytest.raises(InvalidValue, match=r"shape \(2,\)"):
        solver.batch(np.tile(posture.q, (2, 1)), np.array([10.0, 20.0, 30.0]))
    for bad_q in (0.3, posture.q[:3], np.tile(posture.q, (2, 1))):
        with pytest.raises(InvalidValue, match=r"q must have shape \(5,\)"):
            solver(bad_q, 10.0)
    assert solver(posture.q, 10.0).ok


@pytest.mark.skipif(build.compiler() is None, reason="no C compiler")
def test_a_library_others_could_have_written_is_never_loaded(paths, tmp_path, monkeypatch, capsys):
    """A planted library with a matching hash: refused unless it is the caller's own and
    writable by no one else (ssh's rule), said in one line."""
    import shutil

    own = next(build.cache_dir().glob("fl_*.so"))
    lib = tmp_path / own.name
    shutil.copy(own, lib)
    lib.with_suffix(".sha256").write_text(build._sha(lib) + "\n")
    os.chmod(lib, 0o755)
    assert build._load_verified(lib, build.KERNEL_SYMBOLS) is not None  # the caller's own
    assert build._load_verified(lib, ("fl_no_such_symbol",)) is None  # wrong symbols: rebuilt
    cases = [(0o775, "writable by its group"), (0o757, "writable by others")]
    if os.getuid() == 0:
        cases.append(("nobody", "owned by uid 65534"))
    for mode, why in cases:
        monkeypatch.setattr(build, "_warned", False)
        if mode == "nobody":
            os.chmod(lib, 0o755)
            os.chown(lib, 65534, 65534)
        else:
            os.chmod(lib, mode)
        assert build._load_verified(lib, build.KERNEL_SYMBOLS) is None
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and why in err and "not loaded" in err, err
    link = tmp_path / "link.so"
    link.symlink_to(own)
    link.with_suffix(".sha256").write_text(build._sha(own) + "\n")
    assert build.untrusted(link) == "is not a regular file"


def test_a_cache_directory_others_can_write_is_not_used(tmp_path, monkeypatch):
    shared = tmp_path / "shared"
    shared.mkdir()
    os.chmod(shared, 0o777)
    monkeypatch.setenv("FIVELINK_CACHE_DIR", str(shared))
    directory, why = build.trusted_cache_dir()
    assert directory == shared and why == "is writable by others (mode 777)"
    os.chmod(shared, 0o700)
    assert build.trusted_cache_dir() == (shared, None)
    fresh = tmp_path / "a" / "b"
    monkeypatch.setenv("FIVELINK_CACHE_DIR", str(fresh))
    assert build.trusted_cache_dir() == (fresh, None) and fresh.stat().st_mode & 0o777 == 0o700
    os.chmod(tmp_path / "a", 0o777)  # a parent others can write: they could swap the cache
    assert "writable by others" in build.trusted_cache_dir()[1]


@pytest.mark.skipif(build.compiler() is None, reason="no C compiler")
def test_a_shared_cache_directory_runs_the_interpreted_kernel_and_says_so(tmp_path):
    shared = tmp_path / "shared"
    shared.mkdir()
    os.chmod(shared, 0o777)
    (shared / "fl_planted.so").write_bytes(b"\x7fELF not ours")
    slow = _run(_PROBE, {"FIVELINK_CACHE_DIR": str(shared)})
    assert not slow["out"]["compiled"]
    assert slow["err"].count("\n") == 1 and "is writable by others" in slow["err"]
    assert sorted(p.name for p in shared.iterdir()) == ["fl_planted.so"]  # nothing written


def test_the_c_kernel_takes_every_shared_constant_from_the_generated_header():
    """fl_kernel.c mirrors no number by hand: its constants are fl_config.h's, written from
    Python (and part of the compile cache key), and no Python-owned literal is left in it."""
    import re

    from fivelink.kernel import config, qp
    from fivelink.tolerances import FEASIBILITY_TOL_NMM, RESIDUAL_TOL_NMM

    header = config.config_header()
    text = build.KERNEL_C.read_text()
    assert '#include "fl_config.h"' in text
    code = re.sub(r"/\*.*?\*/", "", text, flags=re.S)  # comments may say the numbers
    assert not re.search(r"#define FL_(MMAX|NMAX|MAXIT)\b|FL_SOLVED = 0|L_NDOF,", code)
    for literal in ("1e-9", "1e-7", "1e-12", "1e-13", "1e-14", "1e3", "1e8", "1e-6", "< 5;", "3 * c"):
        assert literal not in code, literal
    defined = dict(re.findall(r"#define (FL_\w+) (\S+)", header))
    assert float(defined["FL_RESIDUAL_TOL"]) == RESIDUAL_TOL_NMM
    assert float(defined["FL_FEASIBILITY_TOL"]) == FEASIBILITY_TOL_NMM
    assert int(defined["FL_MAXIT"]) == qp.MAXIT and int(defined["FL_N_ANGLES"]) == 5
    statuses = re.findall(r"FL_(\w+) = (\d+)", header)
    assert [(n, int(i)) for n, i in statuses] == [(n, i) for i, n in enumerate(qp.STATUS_NAMES)]
    # the info array Python builds has one entry per enumerated field, in order, then the
    # surface of each equilibrium DOF (lay[L_SIZE + j])
    lay = make_layout(fl.build_thumb_model(fl.load_skeleton()), fl.load_tendons())
    info = config.info_values(lay)
    assert len(info) == len(config.INFO_FIELDS) + lay.n_dof
    assert info[config.INFO_FIELDS.index("ARM")] == lay.outputs["moment_arm"][0]
    assert info[len(config.INFO_FIELDS) :] == [0, 0, 1, 1, 2]  # cmc_fe, cmc_aa, mp x 2, ip
    # a changed constant changes the library's key
    key = build.library_key("x", "gcc")
    old = qp.MAXIT
    try:
        qp.MAXIT = old + 1
        assert build.library_key("x", "gcc") != key
    finally:
        qp.MAXIT = old


def test_the_library_key_follows_the_python_the_kernel_is_generated_from(monkeypatch, tmp_path):
    # a change to a block kind's code (not only its letter) is a new compiled library
    from fivelink.kernel import build

    key = build.library_key("x", "gcc")
    fake = tmp_path / "blocks"
    fake.mkdir()
    for f in (build.GENERATOR_SOURCES[2]).glob("*.py"):
        (fake / f.name).write_text(f.read_text())
    sources = (*build.GENERATOR_SOURCES[:2], fake)
    monkeypatch.setattr(build, "GENERATOR_SOURCES", sources)
    assert build.library_key("x", "gcc") == key
    (fake / "e.py").write_text((fake / "e.py").read_text() + "\n# a changed kind\n")
    assert build.library_key("x", "gcc") != key


def test_the_library_key_follows_a_block_kind_registered_from_outside(tmp_path):
    # a plugin's kind: a change to its code (not only its letter) is a new compiled library
    import importlib.util

    from fivelink import blocks
    from fivelink.kernel import build

    plugin = tmp_path / "my_kind.py"
    plugin.write_text(
        "from fivelink.blocks import length_a\n\n"
        "def length(block, positions, radius):\n"
        "    return length_a([positions[p] for p in block.points])\n"
    )
    spec = importlib.util.spec_from_file_location("my_kind", plugin)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    before = build.library_key("x", "gcc")
    blocks.register(blocks.BlockKind("Q", "a plugin's polyline", module.length,
                                     lambda b, at, *_: np.array([at(p) for p in b.points]),
                                     polyline=True, invalid="a zero-length segment"))  # fmt: skip
    try:
        key = build.library_key("x", "gcc")
        assert key != before and build.library_key("x", "gcc") == key
        plugin.write_text(plugin.read_text() + "\n# the plugin changed\n")
        assert build.library_key("x", "gcc") != key
    finally:
        del blocks.BLOCK_KINDS["Q"]
    assert build.library_key("x", "gcc") == before
