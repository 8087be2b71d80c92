"""Studies: the study file, the labelled Zarr store, the local and Dask executors (a real
LocalCluster of two worker processes on 127.0.0.1), resuming after SIGKILL, motion files."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import fivelink as fl
from fivelink.cli import main
from fivelink.exceptions import DataFileError, FivelinkError, InvalidValue
from fivelink.studies import (
    TEMPLATE,
    DaskExecutor,
    LocalExecutor,
    open_results,
    parse_study,
    run_study,
    study_layout,
)
from fivelink.studies.status import FLAG_MEANINGS, NOT_COMPUTED

ROOT = Path(__file__).resolve().parents[1]

STUDY = """\
name = "test-study"
kind = "statics"
postures = ["key-pinch", "tip-pinch"]
loads_N = [10.0, 20.0]
criteria = ["squared-stress"]
[[scenarios]]
label = "intact"
[[scenarios]]
label = "low-median palsy"
palsy = "low-median"
[monte_carlo]
samples = {samples}
seed = 3
sampling = "{sampling}"
chunk_samples = {chunk}
"""


def study(tmp: Path, samples=1500, chunk=512, sampling="sobol"):
    text = STUDY.format(samples=samples, chunk=chunk, sampling=sampling)
    (tmp / "s.toml").write_text(text)
    return parse_study(text, tmp / "s.toml")


def data_equal(a, b) -> None:
    """Every data variable and coordinate of two Datasets bitwise equal."""
    assert set(a.data_vars) == set(b.data_vars)
    for v in a.data_vars:
        x, y = a[v].values, b[v].values
        assert x.dtype == y.dtype and x.shape == y.shape, v
        assert x.tobytes() == y.tobytes(), v
    for c in a.coords:
        assert np.array_equal(a[c].values, b[c].values), c


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("study")
    spec = study(tmp)
    report = run_study(spec, tmp / "local.zarr", executor=LocalExecutor(), progress=False)
    return spec, report, open_results(tmp / "local.zarr").load(), tmp


def test_dataset_dims_units_provenance(local):
    spec, report, ds, _ = local
    assert report.chunks == 3 and report.chunks_run == 3 and report.samples_run == 1500
    assert dict(ds.sizes) == {"sample": 1500, "posture": 2, "load": 2, "scenario": 2,
                              "criterion": 1, "muscle": 9, "joint": 3, "component": 3, "dof": 5}  # fmt: skip
    assert ds.force.dims == ("sample", "posture", "load", "scenario", "criterion", "muscle")
    assert ds.reaction_force.dims[-2:] == ("joint", "component")
    assert list(ds.posture.values) == ["key-pinch", "tip-pinch"]
    assert list(ds.scenario.values) == ["intact", "low-median palsy"]
    assert list(ds.muscle.values) == list(fl.MUSCLE_NAMES)
    assert ds["load"].attrs["units"] == "N" and ds.force.attrs["units"] == "N"
    assert ds.reaction_moment.attrs["units"] == "N mm" and ds.angles.attrs["units"] == "deg"
    assert ds.pcsa.attrs["units"] == "cm2"
    # the status flag variable: CF flag_values / flag_meanings, every code of the kernel
    st = ds.status
    assert st.attrs["flag_values"] == list(FLAG_MEANINGS)
    assert st.attrs["flag_meanings"].split() == list(FLAG_MEANINGS.values())
    assert set(fl.STATUS_REASONS) | {NOT_COMPUTED} == set(FLAG_MEANINGS)
    assert not np.any(st.values == NOT_COMPUTED)
    assert sum(report.status.values()) == st.size
    # the study file and provenance in the attributes
    assert ds.attrs["study_toml"] == spec.text and ds.attrs["study_digest"] == spec.digest
    prov = json.loads(ds.attrs["provenance_json"])
    assert prov["fivelink_version"] == fl.__version__ and prov["tendons"] == list(fl.MUSCLE_NAMES)
    # forces where solved, NaN elsewhere; paralysed muscles carry 0 N
    solved = st.values == 0
    assert np.all(np.isfinite(ds.force.values[solved])) and np.all(np.isnan(ds.force.values[~solved]))
    palsy = fl.io.palsy("low-median")
    for m in palsy.remove:
        f = ds.force.sel(scenario="low-median palsy", muscle=m).values
        assert np.all(f[np.isfinite(f)] == 0.0)
    # the reaction forces scale with the load where both loads are solved (linear statics)
    both = (st.isel(load=0) == 0) & (st.isel(load=1) == 0)
    r10 = ds.reaction_force.isel(load=0).values[both.values]
    r20 = ds.reaction_force.isel(load=1).values[both.values]
    assert both.sum() > 100
    np.testing.assert_allclose(r20, 2 * r10, rtol=1e-6, atol=1e-6)


def test_sample_equals_single_posture_solve(local):
    """A sample's forces are the batched kernel's for its angles and geometry; sample draws
    do not depend on the chunk size (Sobol' points by index)."""
    spec, _, ds, tmp = local
    other = study(tmp, chunk=700)
    assert study_layout(other).chunk_samples == 700
    from fivelink.studies.chunk import _context
    from fivelink.studies.registry import KINDS

    ctx, _ = _context(other)
    part = KINDS["statics"].compute(ctx, 600, 700, 0, 1)  # chunk 0 of 700 has other bounds
    for name in ("angles", "force", "status", "reaction_force"):
        assert part[name].tobytes() == ds[name].values[600:700].tobytes(), name


def test_dask_localcluster_bitwise_equal(local):
    """A real LocalCluster (processes=True, 2 workers, 127.0.0.1), joined by its address."""
    from distributed import LocalCluster

    spec, _, ds, tmp = local
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:  # fmt: skip
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        report = run_study(spec, tmp / "dask.zarr",
                           executor=DaskExecutor(scheduler=cluster.scheduler_address),
                           progress=False)  # fmt: skip
    assert report.chunks_run == 3 and os.getpid() not in report.pids and len(report.pids) >= 1
    data_equal(ds, open_results(tmp / "dask.zarr").load())


def test_workers_option_starts_its_own_localcluster(local):
    """``--workers 2``: a LocalCluster of forked worker processes on 127.0.0.1, the same bytes."""
    spec, _, ds, tmp = local
    report = run_study(spec, tmp / "workers.zarr", executor=DaskExecutor(workers=2), progress=False)
    assert "127.0.0.1" in report.executor and os.getpid() not in report.pids
    data_equal(ds, open_results(tmp / "workers.zarr").load())


def _status_files(store: Path) -> int:
    """Chunks whose status (their completion flag, written last) is on disk."""
    d = store / "status" / "c"
    return sum(p.is_file() and ".partial" not in p.name for p in d.rglob("*")) if d.exists() else 0


def test_sigkill_then_resume_equals_uninterrupted(tmp_path):
    spec = study(tmp_path, samples=6144, chunk=512, sampling="random")
    full = run_study(spec, tmp_path / "full.zarr", progress=False)
    assert full.chunks == 12
    out = tmp_path / "killed.zarr"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "fivelink", "study", "run", str(tmp_path / "s.toml"),
                             "-o", str(out), "--threads", "1", "--no-progress"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)  # fmt: skip
    deadline = time.monotonic() + 120
    while _status_files(out) < 2 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read().decode()[-500:]
    done = _status_files(out)
    assert 2 <= done < 12
    ds = open_results(out).load()
    assert np.any(ds.status.values == NOT_COMPUTED)  # the store says what is missing
    again = run_study(spec, out, progress=False)
    assert again.chunks_run == 12 - done  # only the missing chunks
    data_equal(open_results(tmp_path / "full.zarr").load(), open_results(out).load())
    assert run_study(spec, out, progress=False).chunks_run == 0  # complete: nothing to do


def test_store_of_another_study_is_refused(local, tmp_path):
    _, _, _, tmp = local
    other = parse_study(STUDY.format(samples=100, chunk=0, sampling="sobol"), tmp_path / "o.toml")
    with pytest.raises(InvalidValue, match="holds another study"):
        run_study(other, tmp / "local.zarr", progress=False)


def test_study_file_errors(tmp_path):
    with pytest.raises(DataFileError, match="key 'sampels': unknown key; valid:"):
        parse_study('name = "x"\npostures = ["key-pinch"]\nsampels = 3\n')
    with pytest.raises(DataFileError, match="'cubed-stress' is not one of squared-stress, squared-force"):
        parse_study('name = "x"\npostures = ["key-pinch"]\ncriteria = ["cubed-stress"]\n')
    with pytest.raises(DataFileError, match="kind"):
        parse_study('name = "x"\nkind = "fem"\npostures = ["key-pinch"]\n')
    with pytest.raises(DataFileError, match="same label"):
        parse_study('name = "x"\npostures = ["key-pinch"]\n[[scenarios]]\nlabel = "a"\n[[scenarios]]\nlabel = "a"\n')
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\npostures = ["key-pinch"]\n[[scenarios]]\nlabel = "a"\nwithout = ["XYZ"]\n')
    code = main(["study", "run", str(bad), "-o", str(tmp_path / "b.zarr"), "--no-progress"])
    assert code == 1 and not (tmp_path / "b.zarr").exists()
    assert main(["study", "run", str(bad), "--workers", "0"]) != 0


def test_template_runs_and_cli(tmp_path, capsys):
    assert main(["study", "template", "-o", str(tmp_path / "t.toml")]) == 0
    text = (tmp_path / "t.toml").read_text()
    assert text == TEMPLATE
    assert main(["study", "template", "-o", str(tmp_path / "t.toml")]) == 1  # no overwrite
    small = text.replace("samples = 4096 ", "samples = 64 ")
    (tmp_path / "t.toml").write_text(small)
    capsys.readouterr()
    assert main(["study", "run", str(tmp_path / "t.toml"), "--json", "--no-progress"]) == 0
    doc = json.loads(capsys.readouterr().out)
    from fivelink.schemas import validate

    validate(doc, "study-run")
    assert doc["samples_run"] == 64 and sum(doc["status"].values()) == 64 * 4
    ds = open_results(tmp_path / "t.zarr")
    assert list(ds.scenario.values) == ["intact", "low-median palsy", "ulnar palsy", "without FPL"]


# --------------------------------------------------------------------------- motion files

MOT = """trial
version=1
nRows=3
nColumns=6
inDegrees=yes
endheader
time\tcmc_fe\tcmc_aa\tmp_fe\tmp_aa\tip_fe
0.0\t30\t-5\t20\t0\t20
0.1\t32\t-4\t22\t1\t24
0.2\t34\t-3\t25\t1\t28
"""


def test_mot_round_trip(tmp_path):
    from fivelink.io.motion import motion_columns, read_motion, write_csv, write_storage

    (tmp_path / "a.mot").write_text(MOT)
    m = read_motion(tmp_path / "a.mot")
    assert m.time.tolist() == [0.0, 0.1, 0.2]
    np.testing.assert_allclose(np.degrees(m.q[0]), [30, -5, 20, 0, 20], atol=1e-12)
    write_storage(tmp_path / "b.sto", m.time, motion_columns(m, in_degrees=False), in_degrees=False)
    b = read_motion(tmp_path / "b.sto")
    assert b.q.tobytes() == m.q.tobytes() and b.time.tobytes() == m.time.tobytes()
    write_storage(tmp_path / "c.mot", m.time, motion_columns(m), in_degrees=True)
    np.testing.assert_allclose(read_motion(tmp_path / "c.mot").q, m.q, rtol=0, atol=1e-15)
    cols = {f"{j}_deg": v for j, v in motion_columns(m).items()}
    write_csv(tmp_path / "d.csv", m.time, cols)
    np.testing.assert_allclose(read_motion(tmp_path / "d.csv").q, m.q, rtol=0, atol=1e-15)
    # OpenSim 4 state paths, speed columns ignored
    paths = MOT.replace("\tcmc_fe\t", "\t/jointset/cmc/cmc_fe/value\t/jointset/cmc/cmc_fe/speed\t")
    paths = "\n".join(
        ln.replace("\t30\t", "\t30\t0\t").replace("\t32\t", "\t32\t0\t").replace("\t34\t", "\t34\t0\t")
        for ln in paths.splitlines()
    )
    (tmp_path / "p.sto").write_text(paths + "\n")
    assert read_motion(tmp_path / "p.sto").q.tobytes() == m.q.tobytes()


def test_motion_errors(tmp_path):
    from fivelink.io.motion import read_motion

    (tmp_path / "u.mot").write_text(MOT.replace("cmc_fe\tcmc_aa", "cmc_flexion\tthumb_x"))
    with pytest.raises(DataFileError, match=r"unknown column\(s\) cmc_flexion, thumb_x; valid: time, cmc_fe"):
        read_motion(tmp_path / "u.mot")
    mapped = read_motion(tmp_path / "u.mot", columns={"cmc_flexion": "cmc_fe", "thumb_x": "cmc_aa"})
    assert mapped.columns["cmc_fe"] == "cmc_flexion"
    (tmp_path / "r.mot").write_text(MOT.replace("inDegrees=yes", "inDegrees=no"))
    assert read_motion(tmp_path / "r.mot").q[0, 0] == 30.0  # radians as written
    (tmp_path / "n.mot").write_text(MOT.replace("endheader\n", ""))
    with pytest.raises(DataFileError, match="endheader"):
        read_motion(tmp_path / "n.mot")
    (tmp_path / "c.csv").write_text("time,cmc_fe,cmc_aa,mp_fe,mp_aa,ip_fe\n0,1,2,3,4,5\n")
    with pytest.raises(DataFileError, match="need a unit"):
        read_motion(tmp_path / "c.csv")
    assert main(["solve", "key-pinch", "--motion", str(tmp_path / "u.mot")]) == 1


def test_solve_motion_frames_equal_single_solves(tmp_path, capsys):
    """Each frame's forces are the single-posture solve at the frame's angles."""
    (tmp_path / "a.mot").write_text(MOT)
    assert main(["solve", "key-pinch", "--motion", str(tmp_path / "a.mot"), "-o", str(tmp_path / "f.sto")]) == 0
    assert main(["solve", "key-pinch", "--motion", str(tmp_path / "a.mot"), "-o", str(tmp_path / "f.csv")]) == 0
    assert main(["solve", "key-pinch", "--motion", str(tmp_path / "a.mot"), "-o", str(tmp_path / "f.sto")]) == 1
    from fivelink.io.motion import read_motion

    lines = (tmp_path / "f.sto").read_text().splitlines()
    head = lines[lines.index("endheader") + 1].split("\t")
    table = np.array([[float(v) for v in ln.split("\t")] for ln in lines[lines.index("endheader") + 2 :]])
    csv = np.genfromtxt(tmp_path / "f.csv", delimiter=",", names=True)
    assert csv["FPL_force_N"].tobytes() == table[:, head.index("FPL_force_N")].tobytes()
    skel = fl.load_skeleton()
    paths = fl.compile_paths(fl.build_thumb_model(skel), fl.load_tendons())
    post = fl.load_posture("key-pinch")
    q = read_motion(tmp_path / "a.mot").q
    single = fl.solve_batch(paths, q, load_n=10.0, posture=post)
    for i, m in enumerate(single.muscles):
        np.testing.assert_allclose(table[:, head.index(f"{m}_force_N")], single.forces_N[:, i], rtol=1e-9, atol=1e-9)
    pcsa = np.array([t.pcsa["mobl"] for t in paths.tendons]) * 1e4
    np.testing.assert_allclose(table[:, head.index("FPL_stress_N_per_cm2")], single.forces_N[:, 0] / pcsa[0], rtol=1e-9)
    np.testing.assert_allclose(table[:, head.index("cmc_reaction_x_N")], single.reaction_forces_N[:, 0, 0], rtol=1e-9, atol=1e-9)
    assert main(["solve", "key-pinch", "--motion", str(tmp_path / "a.mot"), "-o", str(tmp_path / "f.zarr")]) == 0
    ds = open_results(tmp_path / "f.zarr")
    assert ds.time.attrs["units"] == "s" and ds.sizes["posture"] == 3
    np.testing.assert_allclose(ds.force.values[0, :, 0, 0, 0, 0], single.forces_N[:, 0], rtol=1e-9)


class ThreadChunks:
    """A registered executor of the recipe: a thread pool, the chunks in reverse order."""

    name = "test_threads"

    def __init__(self, threads: int = 2) -> None:
        self.threads = threads

    def describe(self) -> str:
        return f"test thread pool ({self.threads} threads)"

    def run(self, job, chunks, on_done) -> None:
        from concurrent.futures import ThreadPoolExecutor, as_completed

        from fivelink.studies import run_chunk

        with ThreadPoolExecutor(self.threads) as pool:
            futs = [pool.submit(run_chunk, c, spec=job.spec, store=job.store, threads=1)
                    for c in reversed(list(chunks))]  # fmt: skip
            for f in as_completed(futs):
                on_done(f.result())


def test_a_registered_executor_runs_from_the_command_line(local, capsys):
    from fivelink.studies import EXECUTORS, register_executor

    spec, _, ds, tmp = local
    register_executor("test_threads", ThreadChunks)
    try:
        out = tmp / "threads.zarr"
        argv = ["study", "run", str(spec.path), "-o", str(out), "--no-progress"]
        assert main([*argv, "--executor", "test_threads", "--threads", "2"]) == 0
        assert "test thread pool (2 threads)" in capsys.readouterr().out
        data_equal(ds, open_results(out).load())
        with pytest.raises(InvalidValue, match="taken: .*test_threads"):
            register_executor("test_threads", ThreadChunks)
        # one error line: an unknown name lists the valid ones; an option it does not take
        assert main([*argv, "--force", "--executor", "nope"]) == 1
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "dask, local, test_threads" in err
        assert main([*argv, "--force", "--executor", "local", "--workers", "2"]) == 1
        assert "the local executor takes no --workers (it takes: --threads)" in capsys.readouterr().err
        assert main([*argv, "--force", "--executor", "dask", "--threads", "2"]) == 1
        assert "Dask workers run one thread each" in capsys.readouterr().err
    finally:
        EXECUTORS.pop("test_threads", None)


def test_dask_executor_errors():
    with pytest.raises(InvalidValue, match="tcp://HOST:PORT"):
        DaskExecutor(scheduler="127.0.0.1:1")
    with pytest.raises(FivelinkError):
        from fivelink.studies import executor_for

        executor_for(scheduler="tcp://127.0.0.1:1", workers=2)


# --------------------------------------------------------------------------- simulations


def test_cmc_sweep_on_forked_workers_equals_direct_runs(tmp_path):
    """A CMC parameter sweep: each sample one prestrain, run in forked worker processes, the
    same numbers as the simulation called directly."""
    from fivelink.cmc import build_cmc_model, simulate
    from fivelink.cmc.sim import ramp

    text = ('name = "cmc-sweep"\nkind = "cmc"\n[simulation]\nmuscles = ["EPL"]\nt_end_s = 0.15\n'
            "ligament_prestrain = [0.0, 0.03]\n")  # fmt: skip
    spec = parse_study(text, tmp_path / "c.toml")
    report = run_study(spec, tmp_path / "c.zarr", progress=False)
    assert report.chunks == 2 and os.getpid() not in report.pids  # forked workers ran them
    ds = open_results(tmp_path / "c.zarr").load()
    assert ds.final_angles.dims == ("sample", "scenario", "angle")
    assert ds.final_angles.attrs["units"] == "deg" and list(ds.ligament_prestrain.values) == [0.0, 0.03]
    assert ds.status.attrs["flag_meanings"] == "not_computed completed dislocated"
    sim = simulate(build_cmc_model(ligament_prestrain=0.03), {"EPL": ramp(0.1, 3.3)}, t_end=0.15)
    assert ds.final_angles.values[1, 0, 1] == sim.flexion_deg[-1]
    assert ds.max_contact_force.values[1, 0] == float(np.max(sim.contact_force_n))
    assert ds.final_angles.values[0, 0, 1] != ds.final_angles.values[1, 0, 1]  # the sweep acts
    with pytest.raises(DataFileError, match="simulation.t_end"):
        parse_study(text.replace("0.15", "-1"), tmp_path / "c.toml")
    with pytest.raises(DataFileError, match="key 'simulation.speed': unknown key; valid: ligament_prestrain"):
        parse_study(text + "speed = 2\n", tmp_path / "c.toml")


def test_an_executor_entry_point_that_does_not_load_is_one_error(monkeypatch):
    import importlib.metadata as md

    from fivelink.studies import executor_for
    from fivelink.studies import executors as ex

    broken = md.EntryPoint("broken", "nosuchmodule.sub:Thing", ex.ENTRY_POINT_GROUP)
    monkeypatch.setattr(md, "entry_points", lambda group=None: [broken] if group == ex.ENTRY_POINT_GROUP else [])
    with pytest.raises(FivelinkError, match="executor 'broken' .* does not load: ModuleNotFoundError"):
        executor_for(name="broken")
    assert "broken" not in ex.EXECUTORS
