"""The CMC1 commands' tables (``fivelink cmc muscles | rom | check | arms | simulate``): their
plain-text output, the Markdown tables of ``--markdown`` (written into the docs by
``tools/cmc_readme.py``) and the simulation's figure. Each takes the measurement's record (the
dictionaries of :mod:`fivelink.cmc.experiments`, :mod:`fivelink.cmc.check`,
:mod:`fivelink.cmc.arms`; angles [deg], lengths [mm], forces [N], times [s]) and returns text;
nothing here simulates."""

from __future__ import annotations

from .tables import format_table

#: The what-if muscle lines in words (cmc.whatif.MUSCLE_ANCHORS' keys but the paper's).
MUSCLE_ANCHOR_WORDS = {
    "tendon": "fivelink's tendon segments across the CMC",
    "joint": "tendon segments with their fixed ends moved to the joint",
}

#: A principal radius above this [mm] is printed as flat.
FLAT_MM = 1e4

_LOOSE = (
    "note: the MC1 dislocated in {n} of {of} runs; `fivelink cmc check` measures how loosely "
    "this geometry holds it (README: why the shipped bones do)"
)


def what_if_notices(model) -> list[str]:
    """One line per setting of ``model`` that differs from the paper's model (printed before
    a command's text output)."""
    out = []
    if model.lig_prestrain:
        out.append(
            f"what-if: every ligament starts at a strain of {model.lig_prestrain:g} beyond "
            "eq. 12's (the paper's model: 0)"
        )
    if model.muscle_anchor != "paper":
        out.append(f"what-if: muscle lines: {MUSCLE_ANCHOR_WORDS[model.muscle_anchor]}")
    if model.surfaces != "saddle":
        out.append("what-if: the articular surfaces are the bones' patches dilated")
    if model.muscle_strain == "one":
        out.append("reading: one muscle strain for eq. 5 and eq. 8 (the paper's epsilon)")
    if model.muscle_floor_rule != "numerical":
        out.append(
            "what-if: eq. 12 keeps every muscle at least at its rest length (6.5 % F_max passive)"
        )
    if model.saddle is not None and model.saddle.spec.trapezium_convex != "flexion-extension":
        out.append(
            "what-if: the trapezium convex along abduction-adduction, concave along "
            "flexion-extension (the default: the reverse, Hollister 1992's axes)"
        )
    return out


def _word(d, key, pos, neg) -> str:
    v = d.get(key)
    return "-" if v is None else (pos if v > 0 else neg)


def muscles_markdown(rows: list[dict]) -> str:
    """The README's single-muscle table (``fivelink cmc muscles --markdown``)."""
    out = [
        "| muscle alone | flexion [deg]: last (mean ± oscillation, last 0.1 s) | abduction [deg] "
        "| dislocated at [s] | paper | signs as the paper's | literature |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        cell = {
            k: f"{r[k + '_deg']:+z.1f} ({r[k + '_mean_deg']:+z.1f} ± {r[k + '_amplitude_deg']:.1f})"
            for k in ("flexion", "abduction")
        }
        out.append(
            f"| {r['muscle']} | {cell['flexion']} | {cell['abduction']} | "
            + ("-" if r["dislocated_at_s"] is None else f"{r['dislocated_at_s']:.2f}")
            + " | "
            + ", ".join(
                (
                    _word(r["paper"], "fe", "flexion", "extension"),
                    _word(r["paper"], "aa", "abduction", "adduction"),
                )
            )
            + f" | {'yes' if r['agrees'] else 'no'} | "
            + ", ".join(
                (
                    _word(r["literature"], "fe", "flexion", "extension"),
                    _word(r["literature"], "aa", "abduction", "adduction"),
                )
            )
            + " |"
        )
    agree = sum(r["agrees"] for r in rows)
    out.append("")
    out.append(f"Signs as the paper states them: {agree} of {len(rows)} muscles.")
    return "\n".join(out)


def format_muscles(muscles: list[dict]) -> str:
    """``fivelink cmc muscles``: each muscle alone against the paper's and the literature's
    signs."""

    def angle(r, key):
        return (
            f"{r[key + '_deg']:+z.1f} ({r[key + '_mean_deg']:+z.1f} ± "
            f"{r[key + '_amplitude_deg']:.1f})"
        )

    table: list[list[str]] = [
        [
            r["muscle"],
            angle(r, "flexion"),
            angle(r, "abduction"),
            angle(r, "pronation"),
            _word(r["paper"], "fe", "flexion", "extension")
            + " / "
            + _word(r["paper"], "aa", "abduction", "adduction"),
            "yes" if r["agrees"] else "no",
            _word(r["literature"], "fe", "flexion", "extension")
            + " / "
            + _word(r["literature"], "aa", "abduction", "adduction"),
            "-" if r["dislocated_at_s"] is None else f"{r['dislocated_at_s']:.2f}",
            f"{r['wall_s']:.2f}",
        ]
        for r in muscles
    ]
    out = [
        "Each muscle alone, activation ramped from 0 at 0.1 s at 3.3 /s, 0.5 s simulated: "
        "the MC1's x-z-y angles against its start [deg], last value (mean ± oscillation "
        "amplitude over the last 0.1 s), sampled every 2 ms, before any dislocation (the "
        "MC1 base more than 5 mm from its start)",
        format_table(
            [
                "muscle",
                "flexion [deg]",
                "abduction [deg]",
                "pronation [deg]",
                "paper",
                "agrees",
                "literature (paper's refs.)",
                "dislocated at [s]",
                "wall [s]",
            ],
            table,
        ),
    ]
    agree = sum(r["agrees"] for r in muscles)
    out.append(f"signs as the paper states them: {agree} of {len(muscles)} muscles")
    n_lost = sum(r["dislocated_at_s"] is not None for r in muscles)
    if n_lost:
        out.append(_LOOSE.format(n=n_lost, of=len(muscles)))
    return "\n".join(out)


def format_rom(r: dict) -> str:
    """``fivelink cmc rom``: the four groups' ranges against the paper's, the ligaments that
    hold each group's end and the fixed axes (``r["fixed_axes"]``) beside the five-link
    model's."""
    p = r["paper_deg"]
    rows: list[list[str]] = [
        [k, f"{r[k + '_deg']:.1f}", f"{p[k]:g}"]
        for k in ("flexion", "extension", "abduction", "adduction")
    ]
    rows += [
        [
            "flexion-extension range",
            f"{r['fe_range_deg']:.1f}",
            f"{p['fe_range']:g} (MRI {p['mri_fe']:g}; literature {p['literature_fe']})",
        ],
        [
            "abduction-adduction range",
            f"{r['aa_range_deg']:.1f}",
            f"{p['aa_range']:g} (MRI {p['mri_aa']:g}; literature {p['literature_aa']})",
        ],
    ]
    out = [format_table(["range of motion", "fivelink [deg]", "paper [deg]"], rows)]
    lost = {g: t for g, t in r["dislocated_at_s"].items() if t is not None}
    if lost:
        out.append(
            "dislocated (ranges measured before): "
            + ", ".join(f"{g} at {t:.2f} s" for g, t in lost.items())
        )
        out.append(_LOOSE.format(n=len(lost), of=len(r["dislocated_at_s"])))
    for g, ligs in r["ligaments_at_end"].items():
        taut = sorted(ligs.items(), key=lambda kv: -kv[1]["force_N"])
        out.append(
            f"{g} group, held at its end by: "
            + (
                ", ".join(
                    f"{n} {v['force_N']:.1f} N (+{v['stretch_mm']:.2f} mm; eq. 12's start "
                    f"{v['force_at_start_N']:.1f} N)"
                    for n, v in taut
                )
                or "no ligament"
            )
        )
    out.append(f"simulated {r['simulated_s']:g} s in {r['wall_s']:.1f} s wall")
    for name, a in r["fixed_axes"].items():
        if a is None:
            out.append(f"{name}: no rotation")
            continue
        out.append(
            f"{name}: helical axis {a['angle_between_deg']:.1f} deg from the five-link "
            f"{a['five_link_axis']} axis, {a['distance_mm']:.1f} mm from it; a rotation about "
            f"{a['five_link_axis']} misplaces the MC1 centre by up to "
            f"{a['translation_error_max_mm']:.1f} mm (RMS {a['translation_error_rms_mm']:.1f}); "
            f"the best-fitting fixed axis, {a['best_axis_angle_to_five_link_deg']:.1f} deg from "
            f"{a['five_link_axis']}, by up to {a['best_axis_error_max_mm']:.1f} mm (RMS "
            f"{a['best_axis_error_rms_mm']:.1f})"
        )
    return "\n".join(out)


def rom_markdown(r: dict) -> str:
    """The README's range-of-motion and fixed-axis tables (``fivelink cmc rom --markdown``)."""
    p = r["paper_deg"]
    lost = r["dislocated_at_s"]

    def cell(group: str) -> str:
        v = f"{r[group + '_deg']:.1f}"
        return v + (" (dislocated)" if lost.get(group) is not None else "")

    out = [
        "| range of motion [deg] | fivelink | paper | MRI / literature (paper's) |",
        "|---|---|---|---|",
        *(
            f"| {g} | {cell(g)} | {p[g]:g} | |"
            for g in ("flexion", "extension", "abduction", "adduction")
        ),
        f"| flexion-extension | {r['fe_range_deg']:.1f} | {p['fe_range']:g} | "
        f"{p['mri_fe']:g} / {p['literature_fe'].split(' (')[0]} |",
        f"| abduction-adduction | {r['aa_range_deg']:.1f} | {p['aa_range']:g} | "
        f"{p['mri_aa']:g} / {p['literature_aa'].split(' (')[0]} |",
        "",
        "| motion (simulated) | five-link axis | finite helical axis: angle, distance to it | "
        "error of a rotation about the five-link axis, max / RMS | best-fitting fixed axis: "
        "angle to the five-link one; error max / RMS |",
        "|---|---|---|---|---|",
    ]
    for name, a in r["fixed_axes"].items():
        if a is None:
            out.append(f"| {name} | - | no rotation | - | - |")
            continue
        out.append(
            f"| {name} | {a['five_link_axis']} | {a['angle_between_deg']:.1f} deg, "
            f"{a['distance_mm']:.1f} mm | {a['translation_error_max_mm']:.1f} / "
            f"{a['translation_error_rms_mm']:.1f} mm | "
            f"{a['best_axis_angle_to_five_link_deg']:.1f} deg; {a['best_axis_error_max_mm']:.1f} "
            f"/ {a['best_axis_error_rms_mm']:.1f} mm |"
        )
    return "\n".join(out)


def format_check(c: dict, unseated: str | None = None) -> str:
    """``fivelink cmc check``: the start's surfaces, contact, ligaments and stiffness (``c``:
    :func:`fivelink.cmc.check.start_check`'s record); ``unseated``: the start's message when it
    does not seat the MC1 (:meth:`fivelink.cmc.sim.Start.unseated_message`)."""
    from ..cmc.check import describe

    out = [f"CMC1 geometry: {c['geometry']}"]
    sd = c["saddle"]
    if sd is not None:
        fe = sd["trapezium_convex"] == "flexion-extension"
        first, second = ("flexion-extension", "abduction-adduction")[:: 1 if fe else -1]
        out.append(
            "articular surfaces: a saddle on a saddle (cmc.toml [contact.saddle]): trapezium "
            f"convex along {first} R {sd['trapezium_dv_convex_mm']:g} mm, concave along "
            f"{second} R {sd['trapezium_ru_concave_mm']:g} mm; MC1 base concave along {first} R "
            f"{sd['mc1_dv_concave_mm']:g} mm, convex along {second} R {sd['mc1_ru_convex_mm']:g}"
            f" mm; cartilage {sd['trapezium_cartilage_mm']:g} + {sd['mc1_cartilage_mm']:g} mm, "
            f"overlapping {sd['mean_overlap_mm']:.3f} mm on average ({sd['centre_overlap_mm']:.3f}"
            " mm at the centre) at the reference"
        )
    else:
        out.append("articular surfaces: the bones' patches dilated (a what-if)")
    for bone, parts in c["surfaces"].items():
        for part, s in parts.items():
            shape = " and ".join(
                f"flat along {describe(p['direction'])}"
                if p["radius_mm"] > FLAT_MM
                else f"{'convex' if p['convex'] else 'concave'} along "
                f"{describe(p['direction'])} (R {p['radius_mm']:.1f} mm)"
                for p in s["principal"]
            )
            kind = "a saddle" if s["saddle"] else "not a saddle"
            out.append(
                f"{bone} cartilage, {part} ({s['area_mm2']:.0f} mm²): {shape}: {kind} "
                f"(quadric fit RMS {s['fit_rms_mm']:.2f} mm)"
            )
    r, st = c["reference"], c["start"]
    out.append(
        f"reference position: contact {r['contact_force_N']:.2f} N over "
        f"{r['contact_area_mm2']:.1f} mm² (the preload); eq. 12 leaves {r['eq12_residual_N']:.2g} N "
        f"and {r['eq12_residual_Nmm']:.3g} N·mm unbalanced (the equilibrium search balances "
        "them)"
    )
    out.append(
        f"equilibrium start: {st['moved_mm']:.2f} mm and {st['turned_deg']:.1f} deg from the "
        f"reference; residual {st['residual_force_N']:.1e} N, {st['residual_moment_Nmm']:.1e} "
        f"N·mm; contact {st['contact_force_N']:.2f} N over {st['contact_area_mm2']:.1f} mm²; "
        f"muscles' passive forces {st['muscle_passive_N']:.2f} N in all"
    )
    rows = [
        [g["name"], f"{g['length_mm']:.1f}", f"{g['stretch_mm']:+z.2f}", f"{g['force_N']:.2f}"]
        for g in c["ligaments"]
    ]
    out.append(format_table(["ligament", "length [mm]", "stretch [mm]", "force [N]"], rows))
    k = c["stiffness"]
    kt, kr = k["softest_translation_N_per_mm"], k["softest_rotation_Nmm_per_deg"]
    out.append(
        f"stiffness at the start: softest translation {kt:.2f} N/mm "
        f"({describe(k['softest_translation_direction'])}), softest rotation {kr:.2f} N·mm/deg "
        f"(about {describe(k['softest_rotation_axis'])})"
    )
    if not st["seated"]:
        out.append(f"warning: {unseated}")
    slack = sum(g["stretch_mm"] <= 0 for g in c["ligaments"])
    if slack:
        out.append(
            f"note: {slack} of {len(c['ligaments'])} ligament elements are slack at the start"
        )
    if kt > 0:
        out.append(f"note: 1 N along the softest direction moves the MC1 about {1 / kt:.1f} mm")
    else:
        out.append("warning: the start is not stable: a translation meets no restoring force")
    return "\n".join(out)


def arms_markdown(r: dict) -> str:
    """The README's moment-arm table (``fivelink cmc arms --markdown``)."""

    def mm(v) -> str:
        return "-" if v is None else f"{v:+.1f}"

    out = [
        "| muscle | F/E arm: saddle axis / five-link cmc_fe / effective [mm] | A/A arm: saddle "
        "axis / five-link cmc_aa / effective [mm] | a 1 N pull at the start: flexion, "
        "abduction [deg] | Smutz 1998 (abstract) |",
        "|---|---|---|---|---|",
    ]
    for m in r["muscles"]:
        out.append(
            f"| {m['muscle']} | {mm(m['fe_arm_mm'])} / {mm(m['five_link_fe_arm_mm'])} / "
            f"{mm(m['effective_fe_arm_mm'])} | {mm(m['aa_arm_mm'])} / "
            f"{mm(m['five_link_aa_arm_mm'])} / {mm(m['effective_aa_arm_mm'])} | "
            f"{m['flexion_deg_per_N']:+.3f}, {m['abduction_deg_per_N']:+.3f} | "
            f"{m['smutz1998'] or '-'} |"
        )
    c = r["compliance_deg_per_Nmm"]
    out.append("")
    out.append(
        f"The start's rotational compliance (the MC1 free to translate): {c[0][0]:.4f} deg of "
        f"flexion per N·mm of flexion moment, {c[1][1]:.4f} deg of abduction per N·mm of "
        f"abduction moment, coupled: {c[0][1]:+.4f} deg of flexion per N·mm of abduction "
        f"moment (correlation {r['coupling']:+.2f})."
    )
    return "\n".join(out)


def format_arms(r: dict) -> str:
    """``fivelink cmc arms``: each muscle's moment arms [mm] about the saddle's axes, the
    five-link model's and effective, its 1 N pull's response and the start's compliance (``r``:
    :func:`fivelink.cmc.arms.muscle_arms`'s record)."""
    out = []
    if r["axes"] is not None:
        for name, ax in r["axes"].items():
            out.append(
                f"{name} axis of the saddle: through "
                + ", ".join(f"{v:.1f}" for v in ax["point_mm"])
                + " mm along "
                + ", ".join(f"{v:.2f}" for v in ax["direction"])
                + " (the centre of curvature of the surface convex along the motion)"
            )

    def mm(v) -> str:
        return "-" if v is None else f"{v:+.2f}"

    rows = [
        [
            m["muscle"],
            mm(m["fe_arm_mm"]),
            mm(m["five_link_fe_arm_mm"]),
            mm(m["effective_fe_arm_mm"]),
            mm(m["aa_arm_mm"]),
            mm(m["five_link_aa_arm_mm"]),
            mm(m["effective_aa_arm_mm"]),
            f"{m['flexion_deg_per_N']:+.3f}",
            f"{m['abduction_deg_per_N']:+.3f}",
            m["smutz1998"] or "-",
        ]
        for m in r["muscles"]
    ]
    out.append(
        "moment arms [mm], + flexes / abducts: about the saddle's axes, the five-link model's "
        "CMC axes (same tendon, zero angles) and effective (the start's compliance: the pure "
        "moment that turns the MC1 as far as a 1 N pull does); a 1 N pull's static response"
    )
    out.append(
        format_table(
            [
                "muscle",
                "F/E saddle",
                "F/E five-link",
                "F/E effective",
                "A/A saddle",
                "A/A five-link",
                "A/A effective",
                "flexion [deg/N]",
                "abduction [deg/N]",
                "Smutz 1998 (abstract)",
            ],
            rows,
        )
    )
    c = r["compliance_deg_per_Nmm"]
    out.append(
        f"rotational compliance at the start (translation free) [deg/N·mm]: F/E {c[0][0]:.4f}, "
        f"A/A {c[1][1]:.4f}, flexion per abduction moment {c[0][1]:+.4f} (correlation "
        f"{r['coupling']:+.2f}: a pure adduction moment also extends when positive)"
    )
    return "\n".join(out)


def format_simulation(start, sim) -> str:
    """``fivelink cmc simulate``: the start's residual, the last state before any dislocation
    and the run's cost (``start``: :class:`fivelink.cmc.sim.Start`; ``sim``:
    :class:`fivelink.cmc.sim.Simulation`)."""
    out = [
        f"start: equilibrium residual {start.residual_force_n:.2e} N, "
        f"{start.residual_moment_nmm:.2e} N·mm ({start.moved_mm:.1f} mm from the reference)"
    ]
    lost_at = sim.dislocated_at
    k = -1 if lost_at is None else max(len(sim.t[sim.intact]) - 1, 0)
    out.append(
        f"{'final' if lost_at is None else 'last before the dislocation'} ({sim.t[k]:g} s): "
        f"abduction {sim.abduction_deg[k]:+z.1f} deg, flexion {sim.flexion_deg[k]:+z.1f} deg, "
        f"pronation {sim.pronation_deg[k]:+z.1f} deg; MC1 centre moved "
        f"{(sim.origin_mm[k].round(2) + 0.0).tolist()} mm; contact {sim.contact_force_n[k]:.1f} N"
    )
    if lost_at is not None:
        out.append(
            f"warning: the MC1 dislocated at {lost_at:g} s (its base "
            f"{float(sim.base_moved_mm[-1]):.1f} mm from its start, off its articular seat); "
            "the run stops there"
        )
    out.append(
        f"simulated {sim.t[-1]:g} s in {sim.wall_s:.2f} s wall ({sim.method}, {sim.n_rhs} evaluations)"
    )
    return "\n".join(out)


def plot_simulation(sim, activations: dict[str, float], path) -> None:
    """The MC1's three angles [deg] against time [s] of a simulation, titled with its
    activations, saved to ``path`` (PNG, SVG or PDF)."""
    from .plots import pyplot, save_figure

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for key, label in (
        ("abduction_deg", "abduction"),
        ("flexion_deg", "flexion"),
        ("pronation_deg", "pronation"),
    ):
        ax.plot(sim.t, getattr(sim, key), label=f"{label} [deg]")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("MC1 angle from its start [deg]")
    ax.set_title(
        "CMC1: " + (", ".join(f"{m}={v:g}" for m, v in activations.items()) or "no activation")
    )
    ax.legend()
    save_figure(fig, path, quiet=True)  # the command says what it wrote (not with --json)
