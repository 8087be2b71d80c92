"""compare-paper and the plots."""

from __future__ import annotations

import numpy as np
import pytest

import fivelink as fl
from fivelink import run_report
from fivelink.cli import main
from fivelink.io import load_paper
from fivelink.report import compare_paper


def test_paper_values_are_the_papers():
    paper = load_paper()
    assert paper.postures == ("key-pinch", "screwdriver", "tip-pinch", "wide-grasp")
    assert paper.muscle_forces["FPL"] == (67.8, 93.7, 24.4, 0.0)
    assert paper.joint_forces["cmc"] == (188.5, 241.1, 61.5, 129.2)
    assert paper.cmc_moments == (468.8, 578.6, 487.1, 1597.0)
    assert paper.cmc_ratio == (6.0, 24.0)
    # the paper's own trapezium ratios (6.2 to 24.1) are its claim "6 to 24", rounded
    ratios = [f / 10.0 for f in paper.joint_forces["cmc"]]
    assert min(ratios) == pytest.approx(6.15) and max(ratios) == pytest.approx(24.11)


def test_comparison_cells_and_scaling(paths):
    postures = [fl.load_posture(n) for n in load_paper().postures]
    c10 = compare_paper(run_report(paths, postures, load_n=10.0), 10.0)
    c20 = compare_paper(run_report(paths, postures, load_n=20.0), 20.0)
    assert len(c10.muscles) == 36 and len(c10.joint_forces) == 12
    assert c10.recruitment_agree == c20.recruitment_agree  # linear model: same recruitment
    for a, b in zip(c10.muscles, c20.muscles, strict=True):
        assert b[2] == pytest.approx(2 * a[2], rel=1e-9, abs=1e-9) and b[3] == pytest.approx(
            2 * a[3]
        )
    assert c10.cmc_ratio == pytest.approx(c20.cmc_ratio, rel=1e-9)
    # the recruitment check is what it says: both above or both below the threshold
    for _, _, ours, paper, agree in c10.muscles:
        assert agree == ((ours > 5.0) == (paper > 5.0))


def test_compare_paper_cli(capsys):
    assert main(["compare-paper", "--load", "10"]) == 0
    out = capsys.readouterr().out
    assert "Summary: recruitment agrees in" in out and "CMC force / load" in out
    assert "EMG (Cooney et al.)" in out and "Table 3" in out


def _is_png(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    from PIL import Image

    img = np.asarray(Image.open(path).convert("L"))
    assert img.shape[0] > 200 and img.std() > 5  # an image with content, not a blank


def test_plot_commands(tmp_path, capsys):
    a, b = tmp_path / "arms.png", tmp_path / "forces.png"
    assert main(["plot", "moment-arms", "--muscle", "FPL,EPL", "-o", str(a)]) == 0
    assert main(["plot", "forces", "key-pinch", "tip-pinch", "-o", str(b)]) == 0
    _is_png(a)
    _is_png(b)
    assert main(["plot", "moment-arms", "--muscle", "XYZ", "-o", str(a)]) == 1
    assert "Unknown muscle 'XYZ'" in capsys.readouterr().err


def test_spherical_cmc_moment_arm_panels_follow_the_model_dofs(sph_paths, tmp_path):
    from fivelink.report import plots

    fig = plots.plot_moment_arms(sph_paths, ["FPL"], path=tmp_path / "sph.png")
    titles = [ax.get_title() for ax in fig.axes]
    assert titles == [f"about {d}" for d in sph_paths.thumb.dof_names]
    # the last panel is the IP hinge, swept over ip_fe: its curve is FPL's IP moment arm
    curves = plots.moment_arm_curves(sph_paths, np.zeros(5), n=5)
    angle, grid, arms = curves["ip_fe"]
    assert angle == "ip_fe" and sph_paths.thumb.dof_names[-1] == "ip_fe"
    q = np.zeros(5)
    q[4] = np.radians(grid[2])
    direct = fl.lengths_and_moment_arms(sph_paths, q)[1][0, -1] * 1e3
    assert arms[2, 0] == pytest.approx(direct, rel=1e-12)
    line = fig.axes[-1].get_lines()[0]
    assert line.get_xdata()[0] == pytest.approx(grid[0])
