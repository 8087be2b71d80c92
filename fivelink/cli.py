"""The ``fivelink`` command line. ``main(argv) -> int``; errors are one line on stderr and
exit code 1. Heavy backends (Pinocchio, CasADi, cvxpy) are imported only by the commands
that need them, so ``fivelink --help`` and ``fivelink postures`` start fast.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence

from . import io
from .exceptions import FivelinkError, InvalidValue, UnknownName, UsageError
from .resources import DEFAULT_MODEL
from .spec import JOINT_NAMES, MP_AXIS_ORDERS, PCSA_SETS
from .tables import format_table
from .units import CM2, DEG, MM


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors as one line and exit code 1."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(message)


def parse_angles(text: str | None) -> dict[str, float]:
    """Parse ``cmc_fe=10,ip_fe=20`` into {joint: deg}."""
    if not text:
        return {}
    out: dict[str, float] = {}
    for item in text.split(","):
        item = item.strip()
        if not item:
            continue
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep:
            raise InvalidValue(
                f"--angles: expected joint=deg, got '{item}' (joints: {', '.join(JOINT_NAMES)})"
            )
        if name not in JOINT_NAMES:
            raise UnknownName("joint", name, JOINT_NAMES)
        try:
            deg = float(value)
        except ValueError:
            raise InvalidValue(f"--angles: {name}='{value}' is not a number") from None
        if not math.isfinite(deg):
            raise InvalidValue(f"--angles: {name}={value} is not a finite number")
        out[name] = deg
    return out


def _add_data_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--model", default=DEFAULT_MODEL, help="skeleton: a name in models/ or a .toml path"
    )
    p.add_argument("--models-dir", default=None, help="directory of skeleton files")
    p.add_argument("--tendons", default=None, metavar="DIR", help="directory of tendon files")
    p.add_argument("--postures", default=None, metavar="DIR", help="directory of posture files")
    p.add_argument(
        "--mp-order",
        choices=MP_AXIS_ORDERS,
        default=None,
        help="MP axis order (default: the model file's)",
    )
    p.add_argument("--pcsa-set", choices=PCSA_SETS, default=PCSA_SETS[0], help="PCSA data set")


def _add_posture_options(p: argparse.ArgumentParser, required: bool = False) -> None:
    p.add_argument(
        "posture",
        nargs=None if required else "?",
        help="posture name (see `fivelink postures`) or .toml path",
    )
    p.add_argument(
        "--angles", default=None, help="override or define angles [deg]: cmc_fe=10,ip_fe=20"
    )
    p.add_argument(
        "--allow-out-of-range", action="store_true", help="accept angles outside the joint ranges"
    )


def _skeleton(args):
    return io.load_skeleton(args.model, args.models_dir, args.mp_order)


def _posture_q(args, skeleton):
    """(posture name, posture or None, q [rad]) from the positional posture and --angles."""
    from .model import q_from_angles

    angles = parse_angles(args.angles)
    posture = None
    if args.posture:
        posture = io.load_posture(args.posture, args.postures, skeleton)
    elif not angles:
        raise InvalidValue(
            "give a posture name or --angles (postures: "
            + ", ".join(io.available("postures", args.postures))
            + ")"
        )
    q = q_from_angles(
        skeleton,
        angles,
        base=posture.angles if posture else None,
        degrees=True,
        allow_out_of_range=args.allow_out_of_range,
    )
    name = posture.name if posture else "custom"
    if posture and angles:
        name += " (angles overridden)"
    return name, posture, q


# --------------------------------------------------------------------------- commands


def cmd_postures(args) -> int:
    skeleton = _skeleton(args)
    rows = []
    for name in io.available("postures", args.postures):
        p = io.load_posture(name, args.postures, skeleton)
        angles = ", ".join(f"{p.angles[j] / DEG:g}" for j in JOINT_NAMES)
        load = (
            "-"
            if p.load is None
            else (
                f"{p.load.body} at ({', '.join(f'{v / MM:.1f}' for v in p.load.point)}) mm, "
                f"dir ({', '.join(f'{v:.3f}' for v in p.load.direction)})"
            )
        )
        rows.append([p.name, angles, load, p.description])
    print(
        format_table(
            ["posture", "angles [deg] " + "/".join(JOINT_NAMES), "load", "description"], rows
        )
    )
    return 0


def cmd_muscles(args) -> int:
    tendons = io.load_tendons(args.tendons)
    rows = [
        [
            t.name,
            t.pattern,
            t.pcsa[PCSA_SETS[0]] / CM2,
            t.pcsa[PCSA_SETS[1]] / CM2,
            t.pcsa_source[args.pcsa_set],
        ]
        for t in tendons
    ]
    headers = [
        "muscle",
        "pattern",
        f"PCSA {PCSA_SETS[0]} [cm^2]",
        f"PCSA {PCSA_SETS[1]} [cm^2]",
        f"source ({args.pcsa_set})",
    ]
    print(format_table(headers, rows))
    print(f"\ndefault PCSA set: {PCSA_SETS[0]}; selected: {args.pcsa_set}")
    return 0


def cmd_moment_arms(args) -> int:
    from .model import build_thumb_model
    from .paths import compile_paths, lengths_and_moment_arms

    skeleton = _skeleton(args)
    name, _posture, q = _posture_q(args, skeleton)
    pm = compile_paths(build_thumb_model(skeleton), io.load_tendons(args.tendons))
    length, arms = lengths_and_moment_arms(pm, q, allow_out_of_range=args.allow_out_of_range)
    angles = {j: round(float(a / DEG), 9) for j, a in zip(JOINT_NAMES, q, strict=True)}
    if args.json:
        out = {
            "posture": name,
            "model": skeleton.name,
            "mp_axis_order": skeleton.mp_axis_order,
            "angles_deg": angles,
            "moment_arms_mm": {
                m: {j: float(arms[i, k] / MM) for k, j in enumerate(JOINT_NAMES)}
                for i, m in enumerate(pm.names)
            },
            "length_mm": {m: float(length[i] / MM) for i, m in enumerate(pm.names)},
        }
        print(json.dumps(out, indent=2))
        return 0
    print(f"posture: {name}   model: {skeleton.name} (MP axes {skeleton.mp_axis_order})")
    print("angles [deg]: " + ", ".join(f"{j}={a:g}" for j, a in angles.items()))
    print("moment arms [mm]: + flexes / abducts; virtual work r = -dL/dq\n")
    rows = [
        [m, *(float(arms[i, k] / MM) for k in range(len(JOINT_NAMES))), float(length[i] / MM)]
        for i, m in enumerate(pm.names)
    ]
    print(format_table(["muscle", *(f"{j} [mm]" for j in JOINT_NAMES), "length [mm]"], rows))
    return 0


SOLVER_CHOICES = ("osqp", "clarabel", "ipopt")


def parse_load(text: str) -> float:
    """--load [N]: a finite, non-negative number."""
    try:
        value = float(text)
    except ValueError:
        raise InvalidValue(f"--load: '{text}' is not a number of newtons") from None
    if not math.isfinite(value) or value < 0:
        raise InvalidValue(f"--load must be a finite, non-negative number of newtons, got {text}")
    return value


def parse_without(text: str | None, names: Sequence[str]) -> tuple[str, ...]:
    """--without FPL,APB: muscles that produce no force."""
    if not text:
        return ()
    out = tuple(n.strip() for n in text.split(",") if n.strip())
    for n in out:
        if n not in names:
            raise UnknownName("muscle", n, names)
    return out


def _add_solve_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--load", default="10", help="load magnitude [N] (default 10)")
    p.add_argument("--solver", choices=SOLVER_CHOICES, default="osqp", help="optimization backend")
    p.add_argument(
        "--sigma-max", type=float, default=None, help="optional maximum muscle stress [N/cm^2]"
    )
    p.add_argument("--without", default=None, help="muscles that produce no force: FPL,APB")


def _paths(args, skeleton):
    from .model import build_thumb_model
    from .paths import compile_paths

    return compile_paths(build_thumb_model(skeleton), io.load_tendons(args.tendons))


def cmd_solve(args) -> int:
    from .report import format_result, result_to_csv, result_to_dict, run_posture

    skeleton = _skeleton(args)
    load = parse_load(args.load)
    name, posture, q = _posture_q(args, skeleton)
    if posture is None:
        raise InvalidValue(
            "solve needs a posture (it gives the load); --angles only overrides its angles"
        )
    pm = _paths(args, skeleton)
    res = run_posture(
        pm,
        posture,
        q=q,
        load_n=load,
        solver=args.solver,
        pcsa_set=args.pcsa_set,
        sigma_max=args.sigma_max,
        without=parse_without(args.without, pm.names),
        allow_out_of_range=args.allow_out_of_range,
    )
    if args.json:
        print(json.dumps(result_to_dict(pm, res), indent=2))
    elif args.csv:
        sys.stdout.write(result_to_csv(pm, res))
    else:
        print(format_result(pm, res))
    return 0


def cmd_report(args) -> int:
    from .report import format_report, run_report

    skeleton = _skeleton(args)
    load = parse_load(args.load)
    pm = _paths(args, skeleton)
    postures = [
        io.load_posture(n, args.postures, skeleton) for n in io.available("postures", args.postures)
    ]
    order = ["key-pinch", "screwdriver", "tip-pinch", "wide-grasp"]
    postures.sort(key=lambda p: (order.index(p.name) if p.name in order else len(order), p.name))
    results = run_report(
        pm,
        postures,
        load_n=load,
        solver=args.solver,
        pcsa_set=args.pcsa_set,
        sigma_max=args.sigma_max,
        without=parse_without(args.without, pm.names),
    )
    print(format_report(pm, results, load))
    return 0


def _sorted_postures(args, skeleton, names=None):
    names = list(names) if names else io.available("postures", args.postures)
    postures = [io.load_posture(n, args.postures, skeleton) for n in names]
    order = ["key-pinch", "screwdriver", "tip-pinch", "wide-grasp"]
    if not names or set(names) <= set(order):
        postures.sort(
            key=lambda p: (order.index(p.name) if p.name in order else len(order), p.name)
        )
    return postures


def cmd_compare(args) -> int:
    from .compare import compare_paper, format_comparison
    from .report import run_report

    skeleton = _skeleton(args)
    load = parse_load(args.load)
    pm = _paths(args, skeleton)
    results = run_report(
        pm,
        _sorted_postures(args, skeleton),
        load_n=load,
        solver=args.solver,
        pcsa_set=args.pcsa_set,
        sigma_max=args.sigma_max,
        without=parse_without(args.without, pm.names),
    )
    print(format_comparison(compare_paper(pm, results, load)))
    return 0


def cmd_plot(args) -> int:
    from . import plots

    skeleton = _skeleton(args)
    pm = _paths(args, skeleton)
    if args.what == "moment-arms":
        muscles = parse_without(args.muscle, pm.names) if args.muscle else None
        base = None
        if args.posture_name:
            base = io.load_posture(args.posture_name, args.postures, skeleton).q
        plots.plot_moment_arms(pm, muscles, base, path=args.output)
    else:
        from .report import run_report

        load = parse_load(args.load)
        results = run_report(
            pm,
            _sorted_postures(args, skeleton, args.names),
            load_n=load,
            solver=args.solver,
            pcsa_set=args.pcsa_set,
            sigma_max=args.sigma_max,
            without=parse_without(args.without, pm.names),
        )
        plots.plot_forces(pm, results, path=args.output, stress=args.stress)
    print(f"wrote {args.output}")
    return 0


def cmd_view(args) -> int:
    from .report import run_posture
    from .scene import build_scene

    skeleton = _skeleton(args)
    load = parse_load(args.load)
    _name, posture, q = _posture_q(args, skeleton)
    if posture is None:
        raise InvalidValue(
            "view needs a posture (it gives the load); --angles only overrides its angles"
        )
    pm = _paths(args, skeleton)
    res = run_posture(
        pm,
        posture,
        q=q,
        load_n=load,
        solver=args.solver,
        pcsa_set=args.pcsa_set,
        sigma_max=args.sigma_max,
        without=parse_without(args.without, pm.names),
        allow_out_of_range=args.allow_out_of_range,
    )
    scene = build_scene(pm, res)
    from . import viz

    scales = (
        f"force arrows 1 mm = {scene.force_scale_n_per_mm:g} N, moment arrows 1 mm = "
        f"{scene.moment_scale_nmm_per_mm:g} N·mm, load 1 mm = {scene.load_scale_n_per_mm:g} N"
    )
    if args.html or args.png:
        import tempfile
        from pathlib import Path

        html_path = Path(args.html) if args.html else Path(tempfile.mkdtemp()) / "scene.html"
        viz.write_html(scene, html_path)
        if args.html:
            print(f"wrote {html_path} ({scales})")
        if args.png:
            from .browser import screenshot

            print(f"wrote {screenshot(html_path, args.png)}")
        return 0
    vis = viz.show(scene)
    print(f"meshcat: {vis.url()}   ({scales})")
    if not args.no_browser:
        import webbrowser

        webbrowser.open(vis.url())
    import time

    try:
        if args.seconds is None:
            print("serving; press Ctrl-C to stop")
            while True:
                time.sleep(3600)
        time.sleep(args.seconds)
    except KeyboardInterrupt:
        pass
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="fivelink",
        description="Static musculoskeletal optimization of the thumb (virtual five-link model).",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p = sub.add_parser("postures", help="list the task postures")
    _add_data_options(p)
    p.set_defaults(func=cmd_postures)
    p = sub.add_parser("muscles", help="list the muscles: pattern, PCSA [cm^2], source")
    _add_data_options(p)
    p.set_defaults(func=cmd_muscles)
    p = sub.add_parser(
        "moment-arms", help="moment arms [mm] of the nine muscles about the five hinges"
    )
    _add_data_options(p)
    _add_posture_options(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_moment_arms)
    p = sub.add_parser("solve", help="muscle forces [N] and joint reactions of one posture")
    _add_data_options(p)
    _add_posture_options(p, required=True)
    _add_solve_options(p)
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="print JSON")
    fmt.add_argument("--csv", action="store_true", help="print CSV")
    p.set_defaults(func=cmd_solve)
    p = sub.add_parser("report", help="Tables 1-3 of the paper for the four postures")
    _add_data_options(p)
    _add_solve_options(p)
    p.set_defaults(func=cmd_report)
    p = sub.add_parser(
        "compare-paper", help="our Tables 1-3 next to the paper's, with the recruitment check"
    )
    _add_data_options(p)
    _add_solve_options(p)
    p.set_defaults(func=cmd_compare)
    p = sub.add_parser("plot", help="figures: moment-arms | forces (PNG, SVG or PDF by extension)")
    plot_sub = p.add_subparsers(dest="what", required=True, parser_class=_Parser)
    pa = plot_sub.add_parser(
        "moment-arms", help="moment arm [mm] of each muscle against each hinge angle [deg]"
    )
    _add_data_options(pa)
    pa.add_argument("--muscle", default=None, help="muscles to draw: FPL,EPL (default: all)")
    pa.add_argument(
        "--posture",
        dest="posture_name",
        default=None,
        help="hold the other angles at this posture (default: reference)",
    )
    pa.add_argument("-o", "--output", required=True, help="output file")
    pa.set_defaults(func=cmd_plot)
    pf = plot_sub.add_parser("forces", help="muscle forces [N] per posture as bars")
    _add_data_options(pf)
    _add_solve_options(pf)
    pf.add_argument("names", nargs="*", help="postures (default: all)")
    pf.add_argument("--stress", action="store_true", help="plot stress [N/cm^2] instead of force")
    pf.add_argument("-o", "--output", required=True, help="output file")
    pf.set_defaults(func=cmd_plot)
    p = sub.add_parser(
        "view", help="3D scene: bones, axes, tendons, load and joint reactions (meshcat)"
    )
    _add_data_options(p)
    _add_posture_options(p, required=True)
    _add_solve_options(p)
    p.add_argument(
        "--html", default=None, metavar="FILE", help="write a self-contained page (no server)"
    )
    p.add_argument(
        "--png", default=None, metavar="FILE", help="render a screenshot with headless Chromium"
    )
    p.add_argument(
        "--no-browser", action="store_true", help="do not open a browser on the live viewer"
    )
    p.add_argument(
        "--seconds", type=float, default=None, help="serve the live viewer this long, then exit"
    )
    p.set_defaults(func=cmd_view)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; return the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return int(args.func(args))
    except FivelinkError as exc:
        sys.stderr.write(f"fivelink: error: {exc}\n")
        return 1


def entry() -> None:
    """Console-script entry point."""
    raise SystemExit(main())
