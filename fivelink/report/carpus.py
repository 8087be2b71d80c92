"""The carpus commands' tables (``fivelink carpus check | simulate | paper``): their plain-text
output, the Markdown table of ``carpus paper --markdown`` (the one in ``docs/carpus.md``) and the
simulation's figure. Each takes the measurement's record (the dictionaries of
:func:`fivelink.carpus.sim.parameter_check` and :func:`fivelink.carpus.model.bundle_lengths`,
:class:`fivelink.carpus.sim.Simulation` and the ``(label, simulation, paper, paper's outcome)``
runs of :func:`fivelink.carpus.run_experiments`; lengths [mm], angles [deg], forces [N], moments
[N·mm], times [s]) and returns text; nothing here simulates."""

from __future__ import annotations

from collections.abc import Sequence

from ..carpus.experiments import PAPER_CHECK
from .tables import format_table

#: Gravity [m/s^2] that turns the scaphoid's mass into the weight the check compares with.
G = 9.81

_SIM_HEADERS = ["translation [mm]", "rotation [deg]", "COM moved [mm]", "outcome"]
_PAPER_HEADERS = ["paper [mm]", "paper [deg]", "paper"]
_COST_HEADERS = ["simulated [s]", "wall [s]"]


def _sim_row(label, s, paper=None, seen=None) -> list[str]:
    row = [
        label,
        f"{s.translation_mm:+z.2f}",
        f"{s.rotation_deg:+z.2f}",
        f"{s.displacement_mm:.2f}",
        "dislocated" if s.dislocated else "stays",
    ]
    if paper is not None:
        row += [f"{paper[0]:+z.2f}", f"{paper[1]:+z.2f}", seen]
    return row + [f"{s.t[-1]:g}", f"{s.wall_s:.1f}"]


def _resolve_line(label: str, s) -> str:
    """The fibres' wrapped-path re-solves of a simulation: all converged, or how many did not."""
    if s.resolves_unconverged:
        return (
            f"{label}: {s.resolves_unconverged} of {s.resolves} fibre path re-solves stopped "
            f"at the iteration cap (largest residual node move {s.resolve_residual_mm:.2g} mm)"
        )
    return f"{label}: {s.resolves} fibre path re-solves, all converged"


def _net(rows: list[dict]) -> tuple[float, float, float, float]:
    """Experiment 1 over the postures: the net force's mean and sample standard deviation [N],
    then the net moment's [N·mm]."""
    import numpy as np

    f = np.array([r["force_N"] for r in rows])
    m = np.array([r["moment_Nmm"] for r in rows])
    return f.mean(), f.std(ddof=1), m.mean(), m.std(ddof=1)


def format_check(rows: list[dict], lengths: list[dict], mass_kg: float, paths: Sequence) -> str:
    """``fivelink carpus check``: experiment 1 per posture and over them against the paper, the
    fibres' wrapped paths at the postures (``paths``: each with ``converged`` and ``residual``
    [m]) and each bundle's length range."""
    out = [
        format_table(
            [
                "posture",
                "net force [N]",
                "net moment [N·mm]",
                "contact [N]",
                "ligaments [N]",
                "contact area [mm²]",
                "bundles taut",
            ],
            [
                [
                    r["posture"],
                    f"{r['force_N']:.3f}",
                    f"{r['moment_Nmm']:.3f}",
                    f"{r['contact_N']:.3f}",
                    f"{r['ligament_N']:.3f}",
                    f"{r['contact_area_mm2']:.1f}",
                    str(r["ligaments_active"]),
                ]
                for r in rows
            ],
        )
    ]
    f_mean, f_sd, m_mean, m_sd = _net(rows)
    pf, pm = PAPER_CHECK["force_N"], PAPER_CHECK["moment"]
    out.append(
        f"net force {f_mean:.3f} ± {f_sd:.3f} N, moment {m_mean:.3f} ± {m_sd:.3f} N·mm "
        f"(paper: {pf[0]} ± {pf[1]} N, {pm[0]} ± {pm[1]} 'Nm'; the scaphoid's weight {mass_kg * G:.3f} N)"
    )
    bad = [q.residual for q in paths if not q.converged]
    out.append(
        f"wrapped fibre paths at the postures: {len(paths) - len(bad)} of {len(paths)} converged"
        + (
            f"; {len(bad)} stopped at the iteration cap (largest residual node move "
            f"{max(bad) / 1e-3:.2g} mm)"
            if bad
            else ""
        )
    )
    out.append("")
    out.append(
        format_table(
            [
                "bundle",
                "fibres",
                "shortest [mm]",
                "at",
                "longest [mm]",
                "at",
                "range [mm]",
                "rest [mm]",
            ],
            [
                [
                    b["bundle"],
                    str(b["fibres"]),
                    f"{b['shortest_mm']:.2f}",
                    b["shortest_at"],
                    f"{b['longest_mm']:.2f}",
                    b["longest_at"],
                    f"{b['range_mm']:.2f}",
                    f"{b['rest_mm']:.2f}",
                ]
                for b in lengths
            ],
        )
    )
    out.append("bundle lengths: the mean of each bundle's fibres at each posture")
    return "\n".join(out)


def format_paper(runs: list[tuple], bundles: Sequence[str]) -> str:
    """``fivelink carpus paper``: experiments 2-4 against the paper, then the ligaments of
    experiment 4 (the last run) that were taut at its start or end, in the order ``bundles``."""
    last = runs[-1][1]
    return "\n".join(
        [
            format_table(
                ["experiment", *_SIM_HEADERS, *_PAPER_HEADERS, *_COST_HEADERS],
                [_sim_row(lbl, s, p, seen) for lbl, s, p, seen in runs],
            ),
            "experiment 4, ligaments at the start -> end: "
            + ", ".join(
                f"{b} {last.status_start[b]}->{last.status_end[b]}"
                for b in bundles
                if last.status_start[b] != "slack" or last.status_end[b] != "slack"
            ),
            _resolve_line("experiment 4", last),
        ]
    )


def paper_markdown(rows: list[dict], mass_kg: float, runs: list[tuple]) -> str:
    """The docs' experiment table (``fivelink carpus paper --markdown``): experiment 1 (the
    parameter check's ``rows``; ``mass_kg`` the scaphoid's) and experiments 2-4, each against
    the paper, with the count of outcomes that agree."""
    f_mean, f_sd, m_mean, m_sd = _net(rows)
    pf, pm = PAPER_CHECK["force_N"], PAPER_CHECK["moment"]
    lines = [
        "| experiment | fivelink [mm, deg] | outcome | paper [mm, deg] | paper | wall [s] |",
        "|---|---|---|---|---|---|",
        f"| 1: net force, moment at the imaged postures | {f_mean:.3f} ± {f_sd:.3f} N, "
        f"{m_mean:.2f} ± {m_sd:.2f} N·mm | weight {mass_kg * G:.3f} N | "
        f'{pf[0]} ± {pf[1]} N, {pm[0]} ± {pm[1]} "Nm" | same order as gravity | - |',
    ]
    for label, s, paper, seen in runs:
        n, rest = label.split(" ", 1)
        outcome = "dislocates" if s.dislocated else "stays"
        lines.append(
            f"| {n}: {rest}, {s.t[-1]:g} s | {s.translation_mm:+z.2f}, {s.rotation_deg:+z.2f} | "
            f"{outcome} ({s.displacement_mm:.2f} mm) | {paper[0]:+z.2f}, {paper[1]:+z.2f} | {seen} | "
            f"{s.wall_s:.1f} |"
        )
    agree = sum((s.dislocated) == (seen == "dislocates") for _, s, _, seen in runs)
    lines.append("")
    lines.append(f"Outcomes that agree with the paper: {agree} of {len(runs)}.")
    return "\n".join(lines)


def format_simulation(s) -> str:
    """``fivelink carpus simulate``: the run's motion and cost, then its ligaments at the end
    (or that none acted) and its fibres' path re-solves."""
    label = (
        f"{s.posture}, gravity {s.gravity}, ligaments {'on' if s.ligaments else 'off'}, {s.method}"
    )
    out = [format_table(["run", *_SIM_HEADERS, *_COST_HEADERS], [_sim_row(label, s)])]
    if s.ligaments:
        taut = {b: v for b, v in s.status_end.items() if v != "slack"}
        out.append(
            "ligaments at the end: "
            + (", ".join(f"{b} {v}" for b, v in taut.items()) or "all slack")
        )
        out.append(_resolve_line("fibres", s))
    else:  # the bundles' strain is geometry only: no force acted (issue 29 item 8)
        out.append("ligaments: off (--no-ligaments): no ligament force acted")
    return "\n".join(out)


def plot_simulation(model, s, path) -> None:
    """The scaphoid's centre displacement [mm] and helical rotation from its start [deg]
    against time [s] of a simulation ``s`` of ``model``, saved to ``path`` (PNG, SVG or PDF)."""
    import numpy as np

    from ..carpus.sim import helical
    from .plots import pyplot, save_figure

    plt = pyplot()
    disp = np.linalg.norm(s.positions - s.positions[0], axis=1) * 1e3
    rot = [
        helical(model, s.posture, s.rotations[0], s.positions[0], r, c)[1]
        for r, c in zip(s.rotations, s.positions, strict=True)
    ]
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(s.t, disp, label="centre of mass moved [mm]")
    ax.plot(s.t, rot, label="helical rotation [deg]")
    ax.set_xlabel("time [s]")
    ax.set_title(
        f"scaphoid: {s.posture}, gravity {s.gravity}, ligaments {'on' if s.ligaments else 'off'} ({s.method})"
    )
    ax.legend()
    save_figure(fig, path, quiet=True)
