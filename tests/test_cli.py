"""The command line, called in-process (and once as a subprocess for the start-up cost)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import pytest

from fivelink.cli import main
from fivelink.resources import data_dir
from fivelink.spec import JOINT_NAMES, MUSCLE_NAMES


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_postures_and_muscles(capsys):
    code, out, _ = run(capsys, "postures")
    assert code == 0
    for name in ("key-pinch", "screwdriver", "tip-pinch", "wide-grasp"):
        assert name in out
    code, out, _ = run(capsys, "muscles")
    assert code == 0 and "max force [N]" in out and "PCSA [cm^2]" in out and "EAFAW" in out
    code, out, _ = run(capsys, "muscles", "--capacity", "jacobson-lieber")
    assert code == 0 and "at 35.4 N/cm^2" in out and "Lieber" in out


def test_moment_arms_table(capsys):
    code, out, _ = run(capsys, "moment-arms", "key-pinch")
    assert code == 0
    assert "cmc_fe [mm]" in out and "length [mm]" in out
    assert all(m in out for m in MUSCLE_NAMES)


def test_moment_arms_json_schema(capsys):
    code, out, _ = run(capsys, "moment-arms", "key-pinch", "--json")
    assert code == 0
    doc = json.loads(out)
    assert set(doc["angles_deg"]) == set(JOINT_NAMES)
    assert doc["angles_deg"]["cmc_fe"] == pytest.approx(30.0)
    assert set(doc["moment_arms_mm"]) == set(MUSCLE_NAMES)
    for arms in doc["moment_arms_mm"].values():
        assert set(arms) == set(JOINT_NAMES)
    assert set(doc["length_mm"]) == set(MUSCLE_NAMES)
    assert 20.0 < doc["length_mm"]["FPL"] < 300.0


def test_angles_override_and_define(capsys):
    _, out, _ = run(capsys, "moment-arms", "key-pinch", "--angles", "ip_fe=45", "--json")
    doc = json.loads(out)
    assert doc["angles_deg"]["ip_fe"] == 45.0 and doc["angles_deg"]["cmc_fe"] == pytest.approx(30.0)
    _, out, _ = run(capsys, "moment-arms", "--angles", "mp_fe=10", "--json")
    doc = json.loads(out)
    assert doc["angles_deg"] == {
        "cmc_fe": 0.0,
        "cmc_aa": 0.0,
        "mp_fe": 10.0,
        "mp_aa": 0.0,
        "ip_fe": 0.0,
    }


def test_pcsa_set_and_mp_order_options(capsys):
    assert run(capsys, "muscles", "--pcsa-set", "ruhm")[0] == 0
    _, a, _ = run(capsys, "moment-arms", "tip-pinch", "--json")
    _, b, _ = run(capsys, "moment-arms", "tip-pinch", "--json", "--mp-order", "aa_proximal")
    ra, rb = json.loads(a)["moment_arms_mm"], json.loads(b)["moment_arms_mm"]
    assert ra["FPL"]["mp_aa"] != rb["FPL"]["mp_aa"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["moment-arms", "fist"], "Unknown posture 'fist'. Available: key-pinch"),
        (
            ["moment-arms", "key-pinch", "--angles", "cmc_fe=90"],
            "cmc_fe=90 deg is outside its range [-20, 50]",
        ),
        (["moment-arms", "--angles", "cmc_fe=nan"], "cmc_fe=nan is not a finite number"),
        (["moment-arms", "--angles", "dip=3"], "Unknown joint 'dip'. Available: cmc_aa"),
        (["moment-arms", "--angles", "ip_fe=ten"], "ip_fe='ten' is not a number"),
        (["moment-arms"], "give a posture name or --angles"),
        (["moment-arms", "key-pinch", "--pcsa-set", "x"], "invalid choice: 'x'"),
        (
            ["moment-arms", "key-pinch", "--model", "nope"],
            "Unknown model 'nope'. Available: hollister-ruhm",
        ),
        (["frobnicate"], "invalid choice: 'frobnicate'"),
    ],
)
def test_bad_input_is_one_line_and_exit_1(capsys, argv, message):
    code, out, err = run(capsys, *argv)
    assert code == 1
    assert message in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_usage_errors_exit_1_one_line():
    for argv in (["frobnicate"], ["moment-arms", "key-pinch", "--pcsa-set", "x"]):
        proc = subprocess.run(
            [sys.executable, "-m", "fivelink", *argv], capture_output=True, text=True
        )
        assert proc.returncode == 1
        assert proc.stderr.count("\n") == 1 and "invalid choice" in proc.stderr


def test_malformed_user_file_through_the_cli(tmp_path, capsys):
    tendons = tmp_path / "tendons"
    shutil.copytree(data_dir("tendons"), tendons)
    (tendons / "EPB.toml").write_text("name = 'EPB'\npattern = 'A'\n")
    code, _, err = run(capsys, "moment-arms", "key-pinch", "--tendons", str(tendons))
    assert code == 1 and "EPB.toml: missing key 'points'" in err and err.count("\n") == 1


def test_cli_import_is_light():
    """The package imports its API eagerly (Pinocchio, CasADi), but no optional heavy backend:
    cvxpy, scipy.optimize, matplotlib and meshcat load only when a command needs them."""
    code = (
        "import sys, fivelink.cli; "
        "heavy = ('cvxpy', 'scipy.optimize', 'matplotlib', 'meshcat', 'osqp', 'clarabel'); "
        "print(sorted(m for m in heavy if m in sys.modules))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == "[]"


def test_the_report_packages_modules_are_its_attributes_when_lazy():
    # report/__init__ imports its names on first use; its modules stay attributes of the
    # package as the eager imports made them (fivelink.report.text.format_result)
    code = (
        "import sys, fivelink.report as r; "
        "assert 'fivelink.report.text' not in sys.modules; "
        "print([m.__name__ for m in (r.compare, r.export, r.tables, r.text, r.whatif)]); "
        "print(r.text.format_result is r.format_result)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    names = [f"fivelink.report.{m}" for m in ("compare", "export", "tables", "text", "whatif")]
    assert proc.stdout.split("\n")[:2] == [repr(names), "True"]


SOLVE_KEYS = {
    "posture",
    "load_N",
    "angles_deg",
    "solver",
    "muscles",
    "moment_arms_mm",
    "load_moments_Nmm",
    "residual_Nmm",
    "reactions",
}


def test_solve_json_schema(capsys):
    code, out, _ = run(capsys, "solve", "tip-pinch", "--load", "12.5", "--json")
    assert code == 0
    doc = json.loads(out)
    assert SOLVE_KEYS <= set(doc)
    assert doc["posture"] == "tip-pinch" and doc["load_N"] == 12.5 and doc["solver"] == "exact"
    assert set(doc["muscles"]) == set(MUSCLE_NAMES)
    for m in doc["muscles"].values():
        assert {"force_N", "stress_N_per_cm2", "pcsa_cm2"} <= set(m)
        assert m["stress_N_per_cm2"] == pytest.approx(m["force_N"] / m["pcsa_cm2"])
    assert set(doc["load_moments_Nmm"]) == set(JOINT_NAMES)
    assert max(abs(v) for v in doc["residual_Nmm"].values()) <= 1e-9
    assert set(doc["reactions"]) == {"cmc", "mp", "ip"}
    for r in doc["reactions"].values():
        assert {"force_N", "moment_Nmm", "frame", "compression_N", "shear_N"} <= set(r)
        assert len(r["force_N"]) == 3 and len(r["moment_Nmm"]) == 3


def test_solve_text_and_csv(capsys):
    code, out, _ = run(capsys, "solve", "key-pinch", "--solver", "ipopt")
    assert code == 0
    for header in ("force [N]", "stress [N/cm^2]", "compression [N]", "shear [N]", "|M| [N·mm]"):
        assert header in out
    assert "solver: ipopt" in out
    code, out, _ = run(capsys, "solve", "key-pinch", "--csv")
    assert code == 0 and out.splitlines()[0] == "section,name,quantity,value,unit"


def test_solvers_agree_through_the_cli(capsys):
    forces = {}
    for s in ("osqp", "clarabel", "ipopt"):
        _, out, _ = run(capsys, "solve", "screwdriver", "--solver", s, "--json")
        forces[s] = [m["force_N"] for m in json.loads(out)["muscles"].values()]
    for s in ("clarabel", "ipopt"):
        assert forces[s] == pytest.approx(forces["osqp"], abs=1e-6)


def test_report_tables(capsys):
    code, out, _ = run(capsys, "report", "--load", "10")
    assert code == 0
    for title in (
        "Table 1  Muscle forces [N]",
        "Table 2  Joint force |F| [N]",
        "Table 3  Joint moment |M| [N·mm]",
    ):
        assert title in out
    for posture in ("key-pinch", "screwdriver", "tip-pinch", "wide-grasp"):
        assert f"{posture} [N]" in out
    assert "Trapezium (CMC reaction)" in out and "Proximal phalanx (IP reaction)" in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["solve", "key-pinch", "--solver", "gurobi"], "invalid choice: 'gurobi'"),
        (["solve", "key-pinch", "--load", "-5"], "non-negative number of newtons, got -5"),
        (["solve", "key-pinch", "--load", "nan"], "non-negative number of newtons, got nan"),
        (["solve", "key-pinch", "--load", "ten"], "'ten' is not a number of newtons"),
        (
            ["solve", "key-pinch", "--angles", "mp_aa=40"],
            "mp_aa=40 deg is outside its range [-15, 15]",
        ),
        (["solve", "key-pinch", "--without", "EIP"], "Unknown muscle 'EIP'. Available: ADP"),
        (
            ["solve", "key-pinch", "--sigma-max", "1"],
            "no non-negative muscle forces capped at 1 N/cm^2 (--sigma-max) balance the 10 N load",
        ),
        (["report", "--load", "inf"], "non-negative number of newtons, got inf"),
    ],
)
def test_solve_bad_input(capsys, argv, message):
    code, _, err = run(capsys, *argv)
    assert code == 1 and message in err
    assert err.count("\n") == 1 and "Traceback" not in err


PROVENANCE_KEYS = {
    "fivelink_version",
    "model",
    "model_file",
    "mp_axis_order",
    "tendons",
    "tendon_files",
    "pcsa_set",
    "posture",
    "posture_file",
    "load_N",
    "criterion",
    "solver",
    "scenario",
}


def test_solve_json_and_csv_carry_provenance(capsys):
    code, out, _ = run(capsys, "solve", "key-pinch", "--json", "--pcsa-set", "ruhm", "--load", "7")
    assert code == 0
    prov = json.loads(out)["provenance"]
    assert PROVENANCE_KEYS <= set(prov)
    assert prov["model"] == "hollister-ruhm" and prov["model_file"].endswith("hollister-ruhm.toml")
    assert prov["pcsa_set"] == "ruhm" and prov["load_N"] == 7.0 and prov["scenario"] == "intact"
    assert prov["posture_file"].endswith("key-pinch.toml") and len(prov["tendon_files"]) == 9
    code, out, _ = run(capsys, "solve", "key-pinch", "--csv", "--criterion", "squared-force")
    lines = [r.split(",") for r in out.splitlines()]
    prov_rows = {r[1]: r[3] for r in lines if r[0] == "provenance"}
    assert PROVENANCE_KEYS <= set(prov_rows) and prov_rows["criterion"] == "squared-force"


def test_criterion_changes_the_answer_and_is_reported(capsys):
    _, out2, _ = run(capsys, "solve", "key-pinch", "--json")
    _, outf, _ = run(
        capsys, "solve", "key-pinch", "--json", "--criterion", "force2"
    )  # the old name
    a, b = json.loads(out2), json.loads(outf)
    assert a["criterion"] == "squared-stress" and b["criterion"] == "squared-force"
    fa = [m["force_N"] for m in a["muscles"].values()]
    fb = [m["force_N"] for m in b["muscles"].values()]
    assert max(abs(x - y) for x, y in zip(fa, fb, strict=True)) > 1.0
    # squared force: the objective is the sum of squared forces
    assert b["objective"]["value"] == pytest.approx(sum(f * f for f in fb), rel=1e-12)
    code, _, err = run(capsys, "solve", "key-pinch", "--criterion", "cubic")
    assert code == 1 and "Unknown criterion 'cubic'" in err and "min-max-stress" in err


def test_commands_do_not_load_the_soft_tissue_models(capsys):
    """Registering the CLI imports neither the CMC1 nor the carpus package (a five-link
    command stays fast); their choices are checked against the packages' registries when
    their commands run, and the help lists exactly those."""
    code = (
        "import sys, io, contextlib\n"
        "from fivelink.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    assert main(['solve', 'key-pinch']) == 0\n"
        "print(sorted(m for m in sys.modules if m.startswith(('fivelink.cmc', 'fivelink.carpus'))))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == "[]"
    from fivelink.carpus.sim import GRAVITY, METHODS
    from fivelink.cmc.whatif import MUSCLE_ANCHORS

    for argv, names in (
        (["carpus", "simulate", "-h"], [*GRAVITY, "none"]),
        (["carpus", "simulate", "-h"], list(METHODS)),
        (["cmc", "check", "-h"], list(MUSCLE_ANCHORS)),
    ):
        with pytest.raises(SystemExit):
            main(argv)
        assert "{" + ",".join(names) + "}" in capsys.readouterr().out
    for argv, msg in (
        (["carpus", "simulate", "--gravity", "up"], "valid: palmar, dorsal"),
        (["carpus", "simulate", "--method", "rk4"], "valid: bdf, euler"),
        (["cmc", "simulate", "--muscle-anchor", "origin"], "valid: paper, tendon, joint"),
    ):
        assert main(argv) == 1
        err = capsys.readouterr().err
        assert msg in err and len(err.splitlines()) == 1


def test_the_command_table_is_what_the_groups_register():
    """fivelink.cli.GROUPS (which module registers which command, read before parsing so that
    only the invoked group is registered) matches the groups' own registration."""
    from fivelink import cli
    from fivelink.cli.args import Parser

    for group, commands in cli.GROUPS.items():
        parser = Parser(prog="x")
        sub = parser.add_subparsers(dest="command", parser_class=Parser)
        cli._group(group).register(sub)
        assert tuple(sub.choices) == commands, group
        one_by_one = getattr(cli._group(group), "COMMANDS", None)  # registered one at a time
        assert one_by_one is None or tuple(one_by_one) == commands, group
    parser = cli.build_parser()
    parser.parse_args(["solve", "key-pinch"])
    assert tuple(parser._sub.choices) == ("solve",)  # a command line registers its command
    full = cli.build_parser().add_groups(cli.GROUPS)
    assert "compare-paper" in full.format_help() and "carpus" in full.format_help()


def test_a_solve_registers_and_imports_only_what_it_needs():
    import subprocess
    import sys

    code = (
        "import sys, io, contextlib\n"
        "from fivelink.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    assert main(['solve', 'key-pinch']) == 0\n"
        "unused = ('fivelink.export', 'fivelink.view', 'fivelink.capacity', 'fivelink.cli.cmc',"
        " 'fivelink.sensitivity', 'fivelink.carpus', 'fivelink.cmc')\n"
        "print(sorted(m for m in unused if m in sys.modules))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "[]"


#: What a warm ``fivelink solve key-pinch`` (compile and parse caches filled) does not import:
#: the TOML parser and the key-suggestion matcher (its data files come from the parse cache),
#: the comparison with the paper, numpy.polynomial (the F block's quadrature, used only when
#: the kernel is built), tempfile (only a cache write needs it), OpenSSL (the keys are hashed
#: by fivelink.digest), the what-if and reference data objects (no palsy, transfer or paper),
#: the active-set refinement (the kernel's answer is exact on its active set), the CSV writer.
NOT_IN_A_WARM_SOLVE = (
    "_hashlib",
    "csv",
    "fivelink.activeset",
    "fivelink.spec_whatif",
    "tomllib",
    "difflib",
    "tempfile",
    "numpy.polynomial",
    "fivelink.report.compare",
)


def test_a_warm_solve_imports_no_parser_and_no_presentation_it_does_not_print():
    """The cold CLI's imports (issue 27: ``fivelink solve key-pinch`` <= 0.25 s): a run in a
    fresh process, with the caches an earlier run filled, imports none of
    ``NOT_IN_A_WARM_SOLVE`` and gives the same forces."""
    code = (
        "import sys, io, json, contextlib\n"
        "from fivelink.cli import main\n"
        "out = io.StringIO()\n"
        "with contextlib.redirect_stdout(out):\n"
        "    assert main(['solve', 'key-pinch', '--json']) == 0\n"
        f"print(sorted(m for m in {NOT_IN_A_WARM_SOLVE!r} if m in sys.modules))\n"
        "print(json.loads(out.getvalue())['muscles'])\n"
    )
    first, again = (
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        for _ in range(2)  # the first fills the caches (if no other test did)
    )
    assert first.returncode == 0 and again.returncode == 0, first.stderr + again.stderr
    assert again.stdout.splitlines()[-2] == "[]", again.stdout
    assert again.stdout.splitlines()[-1] == first.stdout.splitlines()[-1]


def test_the_command_line_shortens_openblas_idle_spin_only_in_a_fresh_process():
    """``fivelink.cli`` sets ``OPENBLAS_THREAD_TIMEOUT`` before numpy starts OpenBLAS (its idle
    threads spun ~0.1 s of a core through a cold command), keeps a user's value, and leaves
    a process that had imported numpy alone."""
    import os

    from fivelink.cli import OPENBLAS_THREAD_TIMEOUT

    probe = "import os, fivelink.cli; print(os.environ.get('OPENBLAS_THREAD_TIMEOUT'))"
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_THREAD_TIMEOUT"}
    for code, extra, expected in (
        (probe, {}, OPENBLAS_THREAD_TIMEOUT),
        (probe, {"OPENBLAS_THREAD_TIMEOUT": "25"}, "25"),
        ("import numpy; " + probe, {}, "None"),
    ):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             env={**env, **extra}, check=True).stdout  # fmt: skip
        assert out.strip() == expected, (code, extra)


def test_the_entry_point_still_flushes_and_runs_exit_handlers():
    """``entry`` freezes the objects before the exit (the interpreter's last collection over
    them cost 14 ms of a cold solve): the output is still flushed whole, atexit handlers
    still run, and the exit code is main's."""
    code = (
        "import atexit, sys\n"
        "atexit.register(lambda: print('exit handler ran'))\n"
        "sys.argv = ['fivelink', *sys.argv[1:]]\n"
        "from fivelink.cli import entry\n"
        "entry()\n"
    )
    ok = subprocess.run([sys.executable, "-c", code, "solve", "key-pinch", "--csv"],
                        capture_output=True, text=True)  # fmt: skip
    plain = subprocess.run([sys.executable, "-m", "fivelink", "solve", "key-pinch", "--csv"],
                           capture_output=True, text=True)  # fmt: skip
    assert ok.returncode == 0 and ok.stdout.endswith("exit handler ran\n"), ok.stderr
    assert ok.stdout.removesuffix("exit handler ran\n") == plain.stdout != ""
    bad = subprocess.run([sys.executable, "-c", code, "solve", "nope"], capture_output=True,
                         text=True)  # fmt: skip
    assert bad.returncode == 1 and bad.stdout == "exit handler ran\n"
    assert bad.stderr.startswith("fivelink: error:") and bad.stderr.count("\n") == 1


def test_no_command_is_one_line_listing_the_commands(capsys):
    from fivelink.cli import GROUPS

    assert main([]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("fivelink: error: give a command: postures, ")
    assert all(c in err for cs in GROUPS.values() for c in cs)
