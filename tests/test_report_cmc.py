"""The CMC1 commands' tables (fivelink.report.cmc) on hand-made records: no simulation, so
that every branch (a dislocated run, a missing sign, an axis without rotation) is reached."""

from __future__ import annotations

from fivelink.report.cmc import format_muscles, format_rom, muscles_markdown, rom_markdown


def _muscle(name, fe, aa, lost=None, agrees=True):
    row = {"muscle": name, "dislocated_at_s": lost, "agrees": agrees, "wall_s": 0.5}
    for k, v in (("flexion", fe), ("abduction", aa), ("pronation", -0.0)):
        row |= {f"{k}_deg": v, f"{k}_mean_deg": v, f"{k}_amplitude_deg": 0.04}
    row["paper"] = {"fe": 1.0, "aa": -1.0}
    row["literature"] = {"fe": 1.0}  # no abduction sign: "-"
    return row


ROWS = [_muscle("FPL", 3.25, -0.04), _muscle("APL", -12.0, 8.0, lost=0.3125, agrees=False)]


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def test_the_muscle_tables():
    md = muscles_markdown(ROWS).splitlines()
    width = len(_cells(md[0]))
    assert [len(_cells(x)) for x in md[1:3]] == [width] * 2 and md[1].count("---") == width
    fpl, apl = _cells(md[2]), _cells(md[3])
    assert fpl[:4] == ["FPL", "+3.2 (+3.2 ± 0.0)", "+0.0 (+0.0 ± 0.0)", "-"]  # z: no "-0.0"
    assert apl[3] == "0.31" and apl[4:] == ["flexion, adduction", "no", "flexion, -"]
    assert md[-1] == "Signs as the paper states them: 1 of 2 muscles."
    text = format_muscles(ROWS)
    assert "signs as the paper states them: 1 of 2 muscles" in text
    assert "dislocated in 1 of 2 runs" in text  # the note that sends a user to `cmc check`
    assert "dislocated in" not in format_muscles(ROWS[:1])


def _rom(lost_flexion):
    paper = {"flexion": 38.6, "extension": 7.0, "abduction": 20.0, "adduction": 25.0}
    paper |= {"fe_range": 45.6, "aa_range": 45.0, "mri_fe": 41.0, "mri_aa": 39.0}
    paper |= {"literature_fe": "53 (ref. 6)", "literature_aa": "42 (ref. 6)"}
    axis = {
        "five_link_axis": "cmc_fe",
        "angle_between_deg": 12.0,
        "distance_mm": 3.0,
        "translation_error_max_mm": 1.5,
        "translation_error_rms_mm": 0.75,
        "best_axis_angle_to_five_link_deg": 4.0,
        "best_axis_error_max_mm": 0.5,
        "best_axis_error_rms_mm": 0.25,
    }
    return {
        "paper_deg": paper,
        "flexion_deg": 10.0,
        "extension_deg": 5.0,
        "abduction_deg": 8.0,
        "adduction_deg": 9.0,
        "fe_range_deg": 15.0,
        "aa_range_deg": 17.0,
        "dislocated_at_s": {"flexion": 0.25 if lost_flexion else None, "extension": None},
        "ligaments_at_end": {"flexion": {"DRL": {"force_N": 2.0, "stretch_mm": 0.5,
                                                 "force_at_start_N": 1.0}}, "extension": {}},  # fmt: skip
        "simulated_s": 2.0,
        "wall_s": 1.0,
        "fixed_axes": {"flexion-extension": axis, "abduction-adduction": None},
    }


def test_the_range_of_motion_tables():
    md = rom_markdown(_rom(True)).splitlines()
    assert _cells(md[2]) == ["flexion", "10.0 (dislocated)", "38.6", ""]
    assert _cells(md[6]) == ["flexion-extension", "15.0", "45.6", "41 / 53"]  # ref. dropped
    assert _cells(md[-1]) == ["abduction-adduction", "-", "no rotation", "-", "-"]
    assert _cells(md[-2])[2] == "12.0 deg, 3.0 mm"
    text = format_rom(_rom(True))
    assert "dislocated (ranges measured before): flexion at 0.25 s" in text
    assert "extension group, held at its end by: no ligament" in text
    assert "abduction-adduction: no rotation" in text
    assert "dislocated" not in format_rom(_rom(False))
