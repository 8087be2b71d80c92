"""A plain (non-editable) install carries the data directories."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_wheel_contains_data_and_finds_it(tmp_path):
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            str(ROOT),
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(tmp_path),
        ],
        check=True,
        capture_output=True,
    )
    wheel = next(tmp_path.glob("fivelink-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    for kind, files in {
        "postures": ["key-pinch", "screwdriver", "tip-pinch", "wide-grasp"],
        "tendons": ["FPL", "FPB", "EPL", "EPB", "OPP", "ADP", "APL", "APB", "FDI"],
        "models": ["hollister-ruhm", "spherical-cmc"],
        "transfers": ["opponensplasty-fds4", "adductorplasty-ecrb"],
    }.items():
        for f in files:
            assert f"fivelink/_data/{kind}/{f}.toml" in names
    target = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(target)
    env = dict(os.environ, PYTHONPATH=str(target))
    out = subprocess.run(
        [sys.executable, "-c", "import fivelink.resources as r; print(r.data_dir('tendons'))"],
        check=True,
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
    ).stdout.strip()
    assert out.startswith(str(target))
