"""``fivelink cmc muscles | rom | simulate``: the CMC1 joint as sliding surfaces (paper 000)."""

from __future__ import annotations

import json
import math

from ..exceptions import InvalidValue
from .args import check_output_path


def _activations(text: str | None) -> dict[str, float]:
    out: dict[str, float] = {}
    if not text:
        return out
    for item in text.split(","):
        name, sep, value = item.partition("=")
        if not sep:
            raise InvalidValue(f"--activate: expected MUSCLE=LEVEL (e.g. FPL=1), got {item!r}")
        try:
            level = float(value)
        except ValueError:
            raise InvalidValue(f"--activate: {value!r} is not a number (0 to 1)") from None
        if not (math.isfinite(level) and 0.0 <= level <= 1.0):
            raise InvalidValue(f"--activate: the activation of {name} must be 0 to 1, got {value}")
        out[name.strip()] = level
    return out


def cmd_cmc(args) -> int:
    from ..cmc import build_cmc_model
    from ..cmc.experiments import fixed_axes, rom, single_muscle_table
    from ..cmc.sim import equilibrium_start, ramp, simulate
    from ..report.tables import format_table

    model = build_cmc_model()
    if args.what == "muscles":
        muscles = single_muscle_table(model, progress=args.progress)
        if args.json:
            print(json.dumps(muscles, indent=1))
            return 0

        def word(d, key, pos, neg):
            v = d.get(key)
            return "-" if v is None else (pos if v > 0 else neg)

        table: list[list[str]] = [
            [
                r["muscle"],
                f"{r['flexion_deg']:+.1f}",
                f"{r['abduction_deg']:+.1f}",
                f"{r['pronation_deg']:+.1f}",
                word(r["paper"], "fe", "flexion", "extension")
                + " / "
                + word(r["paper"], "aa", "abduction", "adduction"),
                word(r["literature"], "fe", "flexion", "extension")
                + " / "
                + word(r["literature"], "aa", "abduction", "adduction"),
                "-" if r["dislocated_at_s"] is None else f"{r['dislocated_at_s']:.2f}",
                f"{r['wall_s']:.2f}",
            ]
            for r in muscles
        ]
        print(
            "Each muscle alone, activation ramped from 0 at 0.1 s at 3.3 /s, 0.5 s simulated: "
            "the MC1's final x-z-y angles against its start [deg] (before a dislocation: "
            "contact lost with the MC1 5 mm or more from its start)"
        )
        print(
            format_table(
                [
                    "muscle",
                    "flexion [deg]",
                    "abduction [deg]",
                    "pronation [deg]",
                    "paper",
                    "literature (paper's refs.)",
                    "dislocated at [s]",
                    "wall [s]",
                ],
                table,
            )
        )
        return 0
    if args.what == "rom":
        r = rom(model, progress=args.progress)
        sims = r.pop("_sims")
        axes = fixed_axes(model, sims)
        r["fixed_axes"] = axes
        if args.json:
            print(json.dumps(r, indent=1))
            return 0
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
        print(format_table(["range of motion", "fivelink [deg]", "paper [deg]"], rows))
        lost = {g: t for g, t in r["dislocated_at_s"].items() if t is not None}
        if lost:
            print(
                "dislocated (ranges measured before): "
                + ", ".join(f"{g} at {t:.2f} s" for g, t in lost.items())
            )
        print(f"simulated {r['simulated_s']:g} s in {r['wall_s']:.1f} s wall")
        for name, a in axes.items():
            if a is None:
                print(f"{name}: no rotation")
                continue
            print(
                f"{name}: helical axis {a['angle_between_deg']:.1f} deg from the five-link "
                f"{a['five_link_axis']} axis, {a['distance_mm']:.1f} mm from it; a rotation about "
                f"{a['five_link_axis']} misplaces the MC1 centre by up to "
                f"{a['translation_error_max_mm']:.1f} mm (RMS {a['translation_error_rms_mm']:.1f})"
            )
        return 0
    # simulate
    acts = _activations(args.activate)
    if args.t_end is not None and not (math.isfinite(args.t_end) and args.t_end > 0):
        raise InvalidValue(f"--t-end must be a positive number of seconds, got {args.t_end}")
    if args.plot:
        from .args import FIGURE_SUFFIXES

        check_output_path(args.plot, FIGURE_SUFFIXES, "--plot")
    if args.html:
        check_output_path(args.html, (".html", ".htm"), "--html")
    ramps = {m: ramp(0.1, 3.3, level) for m, level in acts.items()}
    sim = simulate(
        model, ramps, t_end=args.t_end or 0.5, method=args.method, progress=args.progress
    )
    start = equilibrium_start(model)
    if args.plot:
        from ..report.plots import pyplot, save_figure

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
            "CMC1: " + (", ".join(f"{m}={v:g}" for m, v in acts.items()) or "no activation")
        )
        ax.legend()
        save_figure(fig, args.plot)
    if args.html:
        from ..cmc.view import write_cmc_html

        write_cmc_html(model, start, sim, args.html)
    if args.json:
        print(json.dumps(sim.to_dict()))
        return 0
    print(
        f"start: equilibrium residual {start.residual_force_n:.2e} N, "
        f"{start.residual_moment_nmm:.2e} N·mm ({start.moved_mm:.1f} mm from the reference)"
    )
    print(
        f"final ({sim.t[-1]:g} s): abduction {sim.abduction_deg[-1]:+.1f} deg, flexion "
        f"{sim.flexion_deg[-1]:+.1f} deg, pronation {sim.pronation_deg[-1]:+.1f} deg; MC1 centre "
        f"moved {sim.origin_mm[-1].round(2).tolist()} mm; contact {sim.contact_force_n[-1]:.1f} N"
    )
    if sim.contact_force_n[-1] == 0.0 and max(abs(float(x)) for x in sim.origin_mm[-1]) > 5.0:
        print("warning: the articular surfaces lost contact: the MC1 dislocated")
    print(
        f"simulated {sim.t[-1]:g} s in {sim.wall_s:.2f} s wall ({sim.method}, {sim.n_rhs} evaluations)"
    )
    for path, what in ((args.plot, "plot"), (args.html, "page")):
        if path:
            print(f"wrote {path} ({what})")
    return 0


def register(sub) -> None:
    """Add ``cmc`` to the subparsers ``sub``."""
    from .args import Parser

    p = sub.add_parser(
        "cmc", help="the CMC1 joint as sliding surfaces (paper 000): muscles | rom | simulate"
    )
    cs = p.add_subparsers(dest="what", required=True, parser_class=Parser)
    pm = cs.add_parser("muscles", help="each muscle alone: the MC1's motion against the paper's")
    pr = cs.add_parser(
        "rom",
        help="range of motion of the four muscle groups, fixed axes beside the five-link model's",
    )
    ps = cs.add_parser("simulate", help="forward dynamics of the free MC1")
    ps.add_argument(
        "--activate",
        default=None,
        help="MUSCLE=LEVEL,... (AD, APB, OP, FPB, FPL, EPL, EPB, APL), ramped from 0.1 s at 3.3 /s",
    )
    ps.add_argument("--t-end", type=float, default=None, help="simulated time [s] (default 0.5)")
    ps.add_argument(
        "--method",
        choices=("RK45", "LSODA", "Radau", "BDF", "DOP853"),
        default="RK45",
        help="SciPy solve_ivp integrator (error-controlled; default RK45)",
    )
    ps.add_argument(
        "--plot", default=None, metavar="FILE", help="angles against time (PNG, SVG or PDF)"
    )
    ps.add_argument(
        "--html",
        default=None,
        metavar="FILE",
        help="the bones, cartilage pressure and ligament forces as a page",
    )
    for q in (pm, pr, ps):
        q.add_argument("--json", action="store_true", help="print JSON")
        q.add_argument("--progress", action="store_true", help="a progress bar on stderr")
        q.set_defaults(func=cmd_cmc)
