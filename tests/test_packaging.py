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
    # the kernel compiles from its shipped C source; the sensitivity spreads are data
    for f in (
        "fivelink/kernel/fl_kernel.c",
        "fivelink/cmc/cmc_rhs.c",
        "fivelink/data/spreads.toml",
        "fivelink/data/paper.toml",
        "fivelink/data/moment_arms_literature.toml",
        "fivelink/_data/postures/alternatives/wide-grasp-45deg.toml",
        "fivelink/py.typed",  # PEP 561: the package's annotations are for its users' checkers
    ):
        assert f in names, f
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


def test_data_cite_public_sources_not_paths_outside_the_repository():
    files = [
        *ROOT.glob("tendons/*.toml"),
        *ROOT.glob("models/*.toml"),
        *ROOT.glob("postures/*.toml"),
    ]
    files += [*ROOT.glob("transfers/*.toml"), *ROOT.glob("fivelink/data/*.toml")]
    assert len(files) >= 18
    for f in files:
        assert "../" not in f.read_text(), f"{f.name} cites a path outside the repository"


def test_the_shipped_pcsa_table_equals_the_tendon_files():
    import csv

    import fivelink as fl

    rows = {
        (r["muscle"], r["pcsa_set"]): r
        for r in csv.DictReader(open(ROOT / "docs/sources/pcsa.csv"))
    }
    tendons = fl.load_tendons()
    assert len(rows) == 2 * len(tendons)
    for t in tendons:
        for s in fl.spec.TENDON_PCSA_SETS:  # the tendon files' own sets (capacity files: tests/test_strength.py)
            assert float(rows[t.name, s]["pcsa_cm2"]) * 1e-4 == t.pcsa[s]
            assert rows[t.name, s]["source"] == t.pcsa_source[s]


def test_license_file_ships_with_the_declared_licence():
    assert "BSD 3-Clause" in (ROOT / "LICENSE").read_text()
    assert 'license = "BSD-3-Clause"' in (ROOT / "pyproject.toml").read_text()
