"""``fivelink cmc muscles | rom | simulate | check | template``: the CMC1 joint as sliding
surfaces (paper 000)."""

from __future__ import annotations

import math

from ..exceptions import InvalidValue
from ..schemas import emit
from .args import check_output_path

#: Longest simulated time accepted [s]: 20 times the paper's 0.5 s runs.
MAX_T_END_S = 10.0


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
        if name.strip() in out:
            raise InvalidValue(f"--activate: {name.strip()} is given twice")
        out[name.strip()] = level
    return out


def _simulate_options(args) -> None:
    """``cmc simulate``'s options, checked before any work (a bad one after the model's build
    and start search wasted seconds)."""
    _activations(args.activate)
    if args.t_end is not None and not (math.isfinite(args.t_end) and 0 < args.t_end <= MAX_T_END_S):
        raise InvalidValue(
            f"--t-end must be a number of seconds in (0, {MAX_T_END_S:g}] (the paper simulates "
            f"0.5 s; a joint settles well within {MAX_T_END_S:g} s), got {args.t_end}"
        )
    if args.plot:
        from .args import FIGURE_SUFFIXES

        check_output_path(args.plot, FIGURE_SUFFIXES, "--plot")
    if args.html:
        check_output_path(args.html, (".html", ".htm"), "--html")
    if not (math.isfinite(args.ramp_start) and args.ramp_start >= 0):
        raise InvalidValue(
            f"--ramp-start must be a non-negative number of seconds, got {args.ramp_start}"
        )
    if not (math.isfinite(args.ramp_rate) and args.ramp_rate > 0):
        raise InvalidValue(f"--ramp-rate must be a positive number [1/s], got {args.ramp_rate}")


def cmd_cmc(args) -> int:
    from ..cmc import build_cmc_model
    from ..cmc.experiments import fixed_axes, rom, single_muscle_table
    from ..cmc.sim import equilibrium_start, ramp, simulate
    from ..cmc.whatif import settings

    if args.what == "simulate":
        _simulate_options(args)
    model = build_cmc_model(
        geometry=args.geometry,
        ligament_prestrain=args.ligament_prestrain,
        muscle_anchor=args.muscle_anchor,
        surfaces=args.surfaces,
        muscle_strain=args.muscle_strain,
        trapezium_convex=args.trapezium_convex,
        muscle_floor=args.muscle_floor,
    )
    if not getattr(args, "json", False) and args.what != "template":
        from ..report.cmc import what_if_notices

        for line in what_if_notices(model):
            print(line)
    if args.what == "check":
        return _check(model, args.json)
    if args.what == "arms":
        return _arms(model, args.json, args.markdown)
    if args.what == "template":
        from ..cmc.geometry import write_template

        path = write_template(model, args.directory)
        print(f"wrote {path} and the three meshes (edit them for your joint; run with --geometry)")
        return 0
    if args.what == "muscles":
        muscles = single_muscle_table(model, progress=args.progress)
        if args.json:
            emit("cmc-muscles", [{**r, **settings(model)} for r in muscles], indent=1)
            return 0
        from ..report.cmc import format_muscles, muscles_markdown

        print((muscles_markdown if getattr(args, "markdown", False) else format_muscles)(muscles))
        return 0
    if args.what == "rom":
        r = rom(model, progress=args.progress)
        sims = r.pop("_sims")
        axes = fixed_axes(model, sims)
        r["fixed_axes"] = axes
        r.update(settings(model))
        if args.json:
            emit("cmc-rom", r, indent=1)
            return 0
        from ..report.cmc import format_rom, rom_markdown

        print((rom_markdown if getattr(args, "markdown", False) else format_rom)(r))
        return 0
    # simulate (its options checked before the model was built: _simulate_options)
    acts = _activations(args.activate)
    unknown = sorted(set(acts) - set(model.muscle_groups))
    if unknown:  # before the start search, the expensive part
        raise InvalidValue(
            f"--activate: unknown CMC muscle {unknown[0]!r}; valid: {', '.join(model.muscle_groups)}"
        )
    ramps = {m: ramp(args.ramp_start, args.ramp_rate, level) for m, level in acts.items()}
    sim = simulate(
        model, ramps, t_end=args.t_end or 0.5, method=args.method, progress=args.progress
    )
    start = equilibrium_start(model)
    if args.plot:
        from ..report.cmc import plot_simulation

        plot_simulation(sim, acts, args.plot)
    if args.html:
        from ..cmc.view import write_cmc_html

        write_cmc_html(model, start, sim, args.html)
    if args.json:
        emit("cmc-simulate", {**sim.to_dict(), **settings(model)}, indent=None)
        return 0
    from ..report.cmc import format_simulation

    print(format_simulation(start, sim))
    for path, what in ((args.plot, "plot"), (args.html, "page")):
        if path:
            print(f"wrote {path} ({what})")
    return 0


def _check(model, as_json: bool) -> int:
    from ..cmc.check import start_check
    from ..cmc.sim import equilibrium_start
    from ..report.cmc import format_check

    c = start_check(model)
    if as_json:
        emit("cmc-check", c, indent=1)
        return 0
    unseated = None if c["start"]["seated"] else equilibrium_start(model).unseated_message()
    print(format_check(c, unseated))
    return 0


def _arms(model, as_json: bool, markdown: bool) -> int:
    from ..cmc.arms import muscle_arms
    from ..cmc.sim import equilibrium_start, require_seated
    from ..cmc.whatif import settings
    from ..report.cmc import arms_markdown, format_arms

    require_seated(equilibrium_start(model))
    r = muscle_arms(model)
    if as_json:
        emit("cmc-arms", {**r, **settings(model)}, indent=1)
        return 0
    print((arms_markdown if markdown else format_arms)(r))
    return 0


def register(sub) -> None:
    """Add ``cmc`` to the subparsers ``sub``."""
    from .args import Parser

    p = sub.add_parser(
        "cmc",
        help="the CMC1 joint as sliding surfaces (paper 000): muscles | rom | simulate | check | arms | "
        "template",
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
        help="MUSCLE=LEVEL,... (AD, APB, OP, FPB, FPL, EPL, EPB, APL), each ramped to its level",
    )
    ps.add_argument(
        "--ramp-start",
        type=float,
        default=0.1,
        metavar="S",
        help="when the activations start rising [s] (default 0.1, the paper's)",
    )
    ps.add_argument(
        "--ramp-rate",
        type=float,
        default=3.3,
        metavar="R",
        help="how fast they rise [1/s] (default 3.3, the paper's; a large rate is a step)",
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
    pc = cs.add_parser(
        "check", help="the start: surface shapes, contact, ligament stretch, joint stiffness"
    )
    pa = cs.add_parser(
        "arms",
        help="each muscle's moment arms about the saddle's axes, the five-link model's and the "
        "start's compliance",
    )
    pt = cs.add_parser(
        "template",
        help="write the model's bones, ligaments and muscle lines as a geometry directory to edit",
    )
    pt.add_argument("directory", help="the directory to write (created if missing)")
    for q in (pm, pr, ps, pc, pt, pa):
        q.add_argument(
            "--geometry",
            default=None,
            metavar="DIR",
            help="a CMC1 geometry directory (geometry.toml + meshes; see `cmc template`)",
        )
        q.add_argument(
            "--ligament-prestrain",
            type=float,
            default=None,
            metavar="E",
            help="a what-if: every ligament starts at strain E beyond eq. 12's (0 to 0.3; "
            "default the geometry's, else 0, the paper's model)",
        )
        q.add_argument(  # validated by build_cmc_model (cmc.whatif.MUSCLE_ANCHORS), so that
            "--muscle-anchor",  # registering the CLI does not import the CMC1 package
            default=None,
            metavar="{paper,tendon,joint}",
            help="the muscle elements: paper = from an MC1 point near the joint to a "
            "trapezoidal attachment point on the tendon's line (default); what-ifs: tendon = "
            "fivelink's tendon segments across the CMC; joint = their fixed ends moved to the "
            "joint",
        )
        q.add_argument(  # validated by build_cmc_model (cmc.whatif.SURFACES)
            "--surfaces",
            default=None,
            metavar="{saddle,bones}",
            help="the articular surfaces: saddle = a saddle on a saddle from published radii "
            "and cartilage thicknesses (default); bones = a what-if, the bones' patches dilated",
        )
        q.add_argument(
            "--muscle-strain",
            default=None,
            choices=("one", "two"),
            help="eq. 5 and 8's strain: two = active from the reference length, passive from "
            "eq. 12's rest length (default); one = both from eq. 12's rest length (the paper's "
            "single epsilon)",
        )
        q.add_argument(  # validated by build_cmc_model (cmc.saddle.CONVEX_ALONG)
            "--trapezium-convex",
            default=None,
            metavar="{flexion-extension,abduction-adduction}",
            help="which motion runs along the saddle trapezium's convexity: flexion-extension "
            "(default; the F/E axis in the trapezium, Hollister 1992); abduction-adduction = a "
            "what-if, the surfaces turned a quarter turn",
        )
        q.add_argument(  # validated by build_cmc_model (cmc.whatif.MUSCLE_FLOORS)
            "--muscle-floor",
            default=None,
            metavar="{numerical,rest}",
            help="eq. 12's lower bound of a muscle's force: numerical = 0.1 %% F_max "
            "(default); rest = a what-if, its passive force at zero strain (6.5 %% F_max)",
        )
        if q is not pt:
            q.add_argument("--json", action="store_true", help="print JSON")
        if q in (pm, pr, ps):
            q.add_argument("--progress", action="store_true", help="a progress bar on stderr")
        if q in (pm, pr, pa):
            q.add_argument(
                "--markdown", action="store_true", help="print the README's table(s) instead"
            )
        q.set_defaults(func=cmd_cmc)
