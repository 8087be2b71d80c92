"""Clinical what-ifs: paralysis, palsy presets, tendon transfers, moved axes."""

from __future__ import annotations

import numpy as np
import pytest

import fivelink as fl
from fivelink.cli import main
from fivelink.exceptions import DataFileError, InfeasibleLoad, InvalidValue, UnknownName
from fivelink.io import load_transfer, palsies, palsy
from fivelink.io.capacity import capacity_set
from fivelink.problem import build_problem
from fivelink.resources import data_dir
from fivelink.solvers import solve
from fivelink.whatif import apply_transfers, parse_axis_spec, perturb_axis

TRANSFERS = data_dir("tendons").parent / "transfers"


@pytest.mark.parametrize("name", fl.available("postures"))
def test_removing_an_idle_muscle_changes_nothing_and_a_working_one_costs(
    paths, task_postures, name
):
    intact = solve(build_problem(paths, task_postures[name]))
    for m, f in zip(intact.problem.muscles, intact.forces, strict=True):
        try:
            other = solve(build_problem(paths, task_postures[name], without=(m,)))
        except fl.exceptions.InfeasibleLoad:
            assert f > 0  # only a working muscle can be indispensable
            continue
        if f == 0.0:
            kept = [i for i, n in enumerate(intact.problem.muscles) if n != m]
            np.testing.assert_allclose(other.forces, intact.forces[kept], atol=1e-9)
        else:
            assert other.objective > intact.objective * (1 + 1e-9)


def test_palsy_presets():
    table = palsies()
    assert set(table) == {"low-median", "ulnar", "radial"}
    assert set(table["low-median"].remove) == {"APB", "OPP"} and table["low-median"].pcsa_scale == {
        "FPB": 0.5
    }
    assert set(table["ulnar"].remove) == {"ADP", "FDI"} and table["ulnar"].pcsa_scale == {
        "FPB": 0.5
    }
    assert set(table["radial"].remove) == {"EPL", "EPB", "APL"}
    with pytest.raises(
        UnknownName, match="Unknown palsy 'high-ulnar'. Available: low-median, radial, ulnar"
    ):
        palsy("high-ulnar")


def test_half_pcsa_doubles_that_muscles_stress_cost(task_postures, paths):
    p = task_postures["tip-pinch"]
    full = build_problem(paths, p)
    half = build_problem(paths, p, pcsa_scale={"FPB": 0.5})
    i = full.muscles.index("FPB")
    assert half.pcsa[i] == pytest.approx(0.5 * full.pcsa[i])
    assert solve(half).forces[i] < solve(full).forces[i]
    with pytest.raises(InvalidValue, match=r"PCSA scale of FPB must be a kept fraction in \(0, 1\]"):
        build_problem(paths, p, pcsa_scale={"FPB": 0.0})


def test_transfer_reproducing_a_muscles_own_path_reproduces_the_intact_solution(
    tendons, paths, task_postures, tmp_path
):
    apb = next(t for t in tendons if t.name == "APB")
    origin, via = apb.point("origin"), apb.point("via")
    (tmp_path / "apb-copy.toml").write_text(f"""
name = "apb-copy"
source = "test"
[donor]
name = "APBcopy"
pcsa_source = "the APB's own"
[donor.pcsa_cm2]
jacobson-lieber = {apb.pcsa["jacobson-lieber"] * 1e4!r}
ruhm = {apb.pcsa["ruhm"] * 1e4!r}
[donor.force_N]
mobl = {capacity_set("mobl").forces["APB"]!r}
[[points]]
name = "o"
body = "{origin.body}"
position_mm = {[float(v) for v in origin.position * 1e3]!r}
source = "APB origin"
[[points]]
name = "v"
body = "{via.body}"
position_mm = {[float(v) for v in via.position * 1e3]!r}
source = "APB via"
[route]
recipient = "APB"
join_at = "insertion"
""")
    tr = load_transfer(tmp_path / "apb-copy.toml", tendons)
    pm2 = fl.compile_paths(paths.thumb, apply_transfers(tendons, [tr]))
    for posture in task_postures.values():
        intact = solve(build_problem(paths, posture))
        moved = solve(build_problem(pm2, posture, without=("APB",)))
        forces = dict(zip(moved.problem.muscles, moved.forces, strict=True))
        forces["APB"] = forces.pop("APBcopy")
        for m, f in zip(intact.problem.muscles, intact.forces, strict=True):
            assert forces[m] == pytest.approx(f, abs=1e-9)


def test_shipped_transfers_restore_balance(tendons, paths, task_postures):
    for fname, pal, recipient in (
        ("opponensplasty-fds4.toml", "low-median", "APB"),
        ("adductorplasty-ecrb.toml", "ulnar", "ADP"),
    ):
        tr = load_transfer(TRANSFERS / fname, tendons)
        assert tr.recipient == recipient and not tr.donor_is_existing
        pm2 = fl.compile_paths(paths.thumb, apply_transfers(tendons, [tr]))
        p = palsy(pal)
        repaired = solve(
            build_problem(
                pm2, task_postures["key-pinch"], without=p.remove, pcsa_scale=p.pcsa_scale
            )
        )
        intact = solve(build_problem(paths, task_postures["key-pinch"]))
        try:
            impaired = solve(
                build_problem(
                    paths, task_postures["key-pinch"], without=p.remove, pcsa_scale=p.pcsa_scale
                )
            )
        except InfeasibleLoad:  # the palsy cannot hold the pinch at all; the transfer can
            impaired = None
        if impaired is not None:
            assert repaired.objective < impaired.objective
            assert impaired.objective > intact.objective
        assert repaired.forces[repaired.problem.muscles.index(tr.donor)] > 1.0


def test_malformed_transfer_files(tendons, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        'name = "x"\nsource = "t"\n[donor]\nname = "NEW"\npcsa_source = "t"\n[donor.pcsa_cm2]\njacobson-lieber = 1.0\nruhm = 1.0\n[route]\nrecipient = "APB"\njoin_at = "nowhere"\n[[points]]\nname = "p"\nbody = "trapezium"\nposition_mm = [0, 0, 0]\nsource = "t"\n'
    )
    with pytest.raises(DataFileError, match="'route.join_at': 'nowhere' is not one of"):
        load_transfer(bad, tendons)
    bad.write_text('name = "x"\nsource = "t"\n[donor]\nname = "NEW"\n')
    with pytest.raises(DataFileError, match="missing key 'donor.pcsa_cm2'"):
        load_transfer(bad, tendons)
    bad.write_text("name = [")
    with pytest.raises(DataFileError, match="malformed TOML"):
        load_transfer(bad, tendons)


def test_axis_perturbation(skeleton, tendons, paths, task_postures):
    joint, opts = parse_axis_spec("cmc_aa:offset_mm=2,toward=volar,tilt_deg=5,tilt_about=y")
    moved = perturb_axis(skeleton, joint, **opts)
    a0, a1 = skeleton.joint("cmc_aa"), moved.joint("cmc_aa")
    np.testing.assert_allclose(a1.point - a0.point, [2e-3, 0, 0], atol=1e-15)
    th = np.radians(5.0)  # the 5 deg turn about the trapezium y axis, written out here
    rot_y = np.array([[np.cos(th), 0, np.sin(th)], [0, 1, 0], [-np.sin(th), 0, np.cos(th)]])
    np.testing.assert_allclose(a1.direction, rot_y @ a0.direction, atol=1e-14)
    assert np.degrees(np.arccos(a0.direction @ a1.direction)) > 1.0  # the tilt was applied
    assert np.linalg.norm(a1.direction) == pytest.approx(1.0)
    pm2 = fl.compile_paths(fl.build_thumb_model(moved), tendons)
    r0 = fl.lengths_and_moment_arms(paths, task_postures["key-pinch"].q)[1]
    r1 = fl.lengths_and_moment_arms(pm2, task_postures["key-pinch"].q)[1]
    assert np.abs(r1[:, 1] - r0[:, 1]).max() > 1e-4  # the CMC ab-adduction moment arms change
    for spec, msg in (
        ("wrist:offset_mm=1", "Unknown joint 'wrist'"),
        ("cmc_aa:spin=3", "unknown or empty option 'spin=3'"),
        ("cmc_aa:offset_mm=x", "offset_mm='x' is not a number"),
    ):
        with pytest.raises((UnknownName, InvalidValue), match=msg):
            parse_axis_spec(spec)


@pytest.mark.parametrize(
    ("argv", "expect"),
    [
        (["report", "--palsy", "low-median"], "intact | low-median palsy"),
        (["solve", "key-pinch", "--without", "FPL,APB"], "intact | without FPL,APB"),
        (
            [
                "report",
                "--palsy",
                "ulnar",
                "--transfer",
                str(TRANSFERS / "adductorplasty-ecrb.toml"),
            ],
            "restores",
        ),
        (["solve", "tip-pinch", "--axis", "cmc_aa:offset_mm=2,toward=volar"], "cmc_aa moved"),
    ],
)
def test_whatif_cli(capsys, argv, expect):
    assert main(argv) == 0
    assert expect in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["report", "--without", "EIP"], "Unknown muscle 'EIP'. Available: ADP"),
        (["report", "--palsy", "high"], "Unknown palsy 'high'"),
        (["report", "--transfer", "/nonexistent.toml"], "/nonexistent.toml: file not found"),
        (
            ["solve", "key-pinch", "--axis", "cmc_aa:toward=up,offset_mm=1"],
            "Unknown direction 'up'",
        ),
    ],
)
def test_whatif_bad_input(capsys, argv, message):
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_model_from_a_directory(tmp_path, capsys):
    models = tmp_path / "mine"
    models.mkdir()
    text = (data_dir("models") / "hollister-ruhm.toml").read_text()
    (models / "longer.toml").write_text(text.replace('name = "hollister-ruhm"', 'name = "longer"'))
    assert fl.load_skeleton(models).name == "longer"
    (models / "second.toml").write_text(text)
    assert main(["moment-arms", "key-pinch", "--model", str(models)]) == 1
    assert "expected one models file (*.toml) in the directory, found 2" in capsys.readouterr().err


def test_whatif_tables_flag_forces_no_muscle_can_develop(capsys, tendons, paths, task_postures):
    # a scenario's implausible forces are said under its table, as a plain solve says them
    assert main(["report", "--palsy", "low-median"]) == 0
    out = capsys.readouterr().out
    sc = fl.whatif_scenarios(tendons, palsy="low-median")[1]
    o = fl.solve_posture(paths, task_postures["screwdriver"], scenario=sc)
    want = o.solved().warnings()
    assert want and f"  warning: {sc.label}: {want[0]}" in out
    intact = fl.run_posture(paths, task_postures["key-pinch"])
    assert f"{intact.solved().problem.criterion.name} [" in out


def test_an_unknown_transfer_name_lists_the_shipped_ones(capsys, tendons):
    with pytest.raises(UnknownName, match="Available: adductorplasty-ecrb, opponensplasty-fds4"):
        load_transfer("nope", tendons)
    assert main(["report", "--transfer", "nope"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Unknown transfer 'nope'" in err


def test_scenarios_under_different_criteria_say_each_cells_criterion(skeleton, tendons, task_postures):
    from fivelink.report.whatif import format_scenarios
    from fivelink.study import Scenario

    scenarios = [Scenario("a", criterion="squared-force"), Scenario("b", criterion="squared-stress")]
    text = format_scenarios(fl.run(skeleton, tendons, [task_postures["key-pinch"]], scenarios=scenarios))
    row = next(ln for ln in text.splitlines() if ln.startswith("criterion"))
    assert "squared-force" in row and "N^2" in row and "squared-stress" in row and "(N/cm^2)^2" in row
