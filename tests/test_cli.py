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
    assert code == 0 and "PCSA jacobson-lieber [cm^2]" in out and "EAFAF" in out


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
    code = (
        "import sys, fivelink.cli; heavy = ('pinocchio', 'casadi', 'cvxpy', 'meshcat'); "
        "print(sorted(m for m in heavy if m in sys.modules))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == "[]"
