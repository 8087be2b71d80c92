"""The carpus commands' tables (fivelink.report.carpus) on hand-made records: no model and no
simulation, so that every branch (a dislocated run, an unconverged fibre path, the ligaments
off, a run whose outcome the paper contradicts) is reached in milliseconds."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from fivelink.carpus.sim import Simulation
from fivelink.report.carpus import format_check, format_paper, format_simulation, paper_markdown


def _sim(translation, rotation, moved, dislocated, t_end=6.0, ligaments=True, **kw):
    n = 3
    base = {
        "t": np.linspace(0.0, t_end, n),
        "rotations": np.repeat(np.eye(3)[None], n, axis=0),
        "positions": np.zeros((n, 3)),
        "method": "bdf",
        "wall_s": 12.34,
        "n_rhs": 100,
        "posture": "extension",
        "gravity": "palmar",
        "ligaments": ligaments,
        "translation_mm": translation,
        "rotation_deg": rotation,
        "displacement_mm": moved,
        "dislocated": dislocated,
        "status_start": {"RSC": "slack", "SC": "slack", "DIC": "active"},
        "status_end": {"RSC": "slack", "SC": "limit", "DIC": "slack"},
        "contact_area_mm2": np.zeros(n),
    }
    return Simulation(**(base | kw))


RUNS = [
    ("3 extension, palmar", _sim(22.05, 21.39, 86.33, True, t_end=15.0), (-5.28, -2.45), "dislocates"),
    ("2 neutral, dorsal", _sim(4.42, -0.001, 33.32, True), (-0.56, 1.41), "stays"),
    ("4 extension, palmar, ligaments", _sim(0.42, 12.98, 2.76, False, resolves=256,
                                             resolves_unconverged=1, resolve_residual_mm=0.00029),
     (-0.99, -2.45), "stays"),
]  # fmt: skip

#: experiment 1's rows: net force 0.01 and 0.03 N (mean 0.020, sample s.d. 0.014), moment 0.1
#: and 0.3 N·mm (0.20 ± 0.14)
ROWS = [
    {"posture": p, "force_N": f, "moment_Nmm": m, "contact_N": 1.0, "ligament_N": 0.5,
     "contact_area_mm2": 3.25, "ligaments_active": k}
    for p, f, m, k in (("neutral", 0.01, 0.1, 0), ("flexion", 0.03, 0.3, 2))
]  # fmt: skip
MASS_KG = 0.003  # weight 0.029 N


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def test_the_paper_markdown_table():
    md = paper_markdown(ROWS, MASS_KG, RUNS).splitlines()
    width = len(_cells(md[0]))
    assert md[1].count("---") == width and all(len(_cells(x)) == width for x in md[2:5])
    assert _cells(md[2])[1:3] == ["0.020 ± 0.014 N, 0.20 ± 0.14 N·mm", "weight 0.029 N"]
    assert _cells(md[3]) == [
        "3: extension, palmar, 15 s", "+22.05, +21.39", "dislocates (86.33 mm)", "-5.28, -2.45",
        "dislocates", "12.3",
    ]  # fmt: skip
    assert _cells(md[4])[1] == "+4.42, +0.00"  # z: no "-0.00"
    assert _cells(md[5])[2] == "stays (2.76 mm)"
    # agree: 3 (both dislocate) and 4 (both stay); 2 dislocates where the paper's stays
    assert md[-2:] == ["", "Outcomes that agree with the paper: 2 of 3."]


def test_the_paper_text_names_experiment_4s_taut_ligaments_in_the_bundles_order():
    text = format_paper(RUNS, ["DIC", "SC", "RSC"]).splitlines()
    assert text[0].split()[:3] == ["experiment", "translation", "[mm]"]
    row = text[2].split("  ")
    assert [c.strip() for c in row if c.strip()][1:] == [
        "+22.05", "+21.39", "86.33", "dislocated", "-5.28", "-2.45", "dislocates", "15", "12.3",
    ]  # fmt: skip
    assert (
        text[-2]
        == "experiment 4, ligaments at the start -> end: DIC active->slack, SC slack->limit"
    )
    assert text[-1] == (
        "experiment 4: 1 of 256 fibre path re-solves stopped at the iteration cap (largest "
        "residual node move 0.00029 mm)"
    )


def test_the_simulation_text_with_and_without_ligaments():
    on = format_simulation(_sim(0.04, 2.45, 0.32, False, t_end=0.1, resolves=32)).splitlines()
    assert on[2].startswith("extension, gravity palmar, ligaments on, bdf  +0.04")
    assert on[2].split()[-2:] == ["0.1", "12.3"]
    assert on[3:] == [
        "ligaments at the end: SC limit",
        "fibres: 32 fibre path re-solves, all converged",
    ]
    slack = {"RSC": "slack", "SC": "slack", "DIC": "slack"}
    assert format_simulation(_sim(0, 0, 0, False, status_end=slack)).splitlines()[3] == (
        "ligaments at the end: all slack"
    )
    off = format_simulation(_sim(0.18, 2.2, 0.33, False, ligaments=False)).splitlines()
    assert "ligaments off" in off[2] and off[3:] == [
        "ligaments: off (--no-ligaments): no ligament force acted"
    ]


class _Path(NamedTuple):
    converged: bool
    residual: float  # [m]


def test_the_check_text():
    lengths = [{"bundle": "SC", "fibres": 3, "shortest_mm": 5.0, "shortest_at": "flexion",
                "longest_mm": 7.25, "longest_at": "neutral", "range_mm": 2.25, "rest_mm": 6.0}]  # fmt: skip
    text = format_check(ROWS, lengths, MASS_KG, [_Path(True, 0.0), _Path(False, 2.9e-7)])
    lines = text.splitlines()
    assert lines[2].split() == ["neutral", "0.010", "0.100", "1.000", "0.500", "3.2", "0"]
    assert lines[4].startswith("net force 0.020 ± 0.014 N, moment 0.200 ± 0.141 N·mm (paper: 0.15")
    assert lines[4].endswith("the scaphoid's weight 0.029 N)")
    assert lines[5] == (
        "wrapped fibre paths at the postures: 1 of 2 converged; 1 stopped at the iteration cap "
        "(largest residual node move 0.00029 mm)"
    )
    assert lines[6] == "" and lines[9].split() == ["SC", "3", "5.00", "flexion", "7.25",
                                                  "neutral", "2.25", "6.00"]  # fmt: skip
    assert lines[-1] == "bundle lengths: the mean of each bundle's fibres at each posture"
    ok = format_check(ROWS, lengths, MASS_KG, [_Path(True, 0.0)]).splitlines()[5]
    assert ok == "wrapped fibre paths at the postures: 1 of 1 converged"
