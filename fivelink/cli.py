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
    from .paths import lengths_and_moment_arms

    skeleton = _skeleton(args)
    name, _posture, q = _posture_q(args, skeleton)
    pm = _paths(skeleton, io.load_tendons(args.tendons))
    length, arms = lengths_and_moment_arms(pm, q, allow_out_of_range=args.allow_out_of_range)
    angles = {j: round(float(a / DEG), 9) for j, a in zip(JOINT_NAMES, q, strict=True)}
    if args.json:
        out = {
            "posture": name,
            "model": skeleton.name,
            "mp_axis_order": skeleton.mp_axis_order,
            "angles_deg": angles,
            "moment_arms_mm": {
                m: {j: float(arms[i, k] / MM) for k, j in enumerate(pm.thumb.dof_names)}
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
        [
            m,
            *(float(arms[i, k] / MM) for k in range(len(pm.thumb.dof_names))),
            float(length[i] / MM),
        ]
        for i, m in enumerate(pm.names)
    ]
    print(format_table(["muscle", *(f"{j} [mm]" for j in pm.thumb.dof_names), "length [mm]"], rows))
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
    p.add_argument("--palsy", default=None, help="nerve-palsy preset: low-median, ulnar, radial")
    p.add_argument(
        "--transfer",
        action="append",
        default=[],
        metavar="FILE",
        help="tendon transfer file (repeatable)",
    )
    p.add_argument(
        "--axis",
        action="append",
        default=[],
        metavar="SPEC",
        help="move/tilt a hinge axis: cmc_aa:offset_mm=2,toward=volar,tilt_deg=5,tilt_about=y (repeatable)",
    )


def _paths(skeleton, tendons):
    from .model import build_thumb_model
    from .paths import compile_paths

    return compile_paths(build_thumb_model(skeleton), tendons)


def _scenarios(args, skeleton) -> list[dict]:
    """The intact thumb and, for a what-if, the impaired one (and the one with its transfers).
    Each: label, pm (compiled paths), without, pcsa_scale."""
    from . import whatif

    tendons = io.load_tendons(args.tendons)
    names = [t.name for t in tendons]
    without = parse_without(args.without, names)
    scale: dict[str, float] = {}
    label = []
    if args.palsy:
        pal = whatif.palsy(args.palsy)
        without = tuple(dict.fromkeys((*pal.remove, *without)))
        scale = dict(pal.pcsa_scale)
        label.append(f"{args.palsy} palsy")
    if args.without:
        label.append("without " + ",".join(parse_without(args.without, names)))
    moved = skeleton
    for spec in args.axis:
        joint, opts = whatif.parse_axis_spec(spec)
        moved = whatif.perturb_axis(moved, joint, **opts)
        label.append(f"{joint} moved")
    transfers = [whatif.load_transfer(f, tendons) for f in args.transfer]
    scale = {m: v for m, v in scale.items() if m not in without}
    intact = {"label": "intact", "pm": _paths(skeleton, tendons), "without": (), "pcsa_scale": {}}
    if not (without or scale or args.axis or transfers):
        return [intact]
    out = [intact]
    if without or scale or args.axis:
        out.append(
            {
                "label": "; ".join(label),
                "pm": _paths(moved, tendons),
                "without": without,
                "pcsa_scale": scale,
            }
        )
    if transfers:
        donors = tuple(t.donor for t in transfers if t.donor_is_existing)
        out.append(
            {
                "label": ("; ".join(label) + " + " if label else "")
                + " + ".join(t.name for t in transfers),
                "pm": _paths(moved, whatif.apply_transfers(tendons, transfers)),
                "without": tuple(m for m in without if m not in donors),
                "pcsa_scale": scale,
            }
        )
    return out


def _solve_kwargs(args, load):
    return {
        "load_n": load,
        "solver": args.solver,
        "pcsa_set": args.pcsa_set,
        "sigma_max": args.sigma_max,
    }


def _sorted_postures(args, skeleton, names=None):
    names = list(names) if names else io.available("postures", args.postures)
    postures = [io.load_posture(n, args.postures, skeleton) for n in names]
    order = ["key-pinch", "screwdriver", "tip-pinch", "wide-grasp"]
    if set(names) <= set(order):
        postures.sort(
            key=lambda p: (order.index(p.name) if p.name in order else len(order), p.name)
        )
    return postures


def _run_scenarios(args, skeleton, postures, load, q=None):
    from .report import run_report
    from .whatif import Scenario

    out = []
    for sc in _scenarios(args, skeleton):
        kw = _solve_kwargs(args, load) | {"without": sc["without"], "pcsa_scale": sc["pcsa_scale"]}
        if q is not None:
            kw |= {"q": q, "allow_out_of_range": args.allow_out_of_range}
        out.append(Scenario(sc["label"], sc["pm"], run_report(sc["pm"], postures, **kw)))
    return out


def _one_posture(args, verb: str):
    """The scenarios of one posture for ``solve`` and ``view``: (scenarios, posture, load)."""
    skeleton = _skeleton(args)
    load = parse_load(args.load)
    _name, posture, q = _posture_q(args, skeleton)
    if posture is None:
        raise InvalidValue(
            f"{verb} needs a posture (it gives the load); --angles only overrides its angles"
        )
    return _run_scenarios(args, skeleton, [posture], load, q=q), posture, load


def cmd_solve(args) -> int:
    from .report import format_result, result_to_csv, result_to_dict
    from .whatif import format_scenarios

    scenarios, posture, load = _one_posture(args, "solve")
    last = scenarios[-1]
    res = last.results[posture.name]
    if len(scenarios) > 1 and not (args.json or args.csv):
        print(format_scenarios(scenarios, load))
        return 0
    if not hasattr(res, "solution"):
        raise res  # the one posture could not be balanced
    if args.json:
        print(json.dumps(result_to_dict(last.pm, res), indent=2))
    elif args.csv:
        sys.stdout.write(result_to_csv(last.pm, res))
    else:
        print(format_result(last.pm, res))
    return 0


def cmd_report(args) -> int:
    from .report import format_report
    from .whatif import format_scenarios

    skeleton = _skeleton(args)
    load = parse_load(args.load)
    scenarios = _run_scenarios(args, skeleton, _sorted_postures(args, skeleton), load)
    if len(scenarios) > 1:
        print(format_scenarios(scenarios, load))
    else:
        print(format_report(scenarios[0].pm, scenarios[0].results, load))
    return 0


def cmd_compare(args) -> int:
    from .compare import compare_paper, format_comparison

    skeleton = _skeleton(args)
    load = parse_load(args.load)
    last = _run_scenarios(args, skeleton, _sorted_postures(args, skeleton), load)[-1]
    print(format_comparison(compare_paper(last.pm, last.results, load)))
    return 0


def cmd_plot(args) -> int:
    from . import plots

    skeleton = _skeleton(args)
    if args.what == "moment-arms":
        pm = _paths(skeleton, io.load_tendons(args.tendons))
        muscles = parse_without(args.muscle, pm.names) if args.muscle else None
        base = (
            io.load_posture(args.posture_name, args.postures, skeleton).q
            if args.posture_name
            else None
        )
        plots.plot_moment_arms(pm, muscles, base, path=args.output)
    else:
        load = parse_load(args.load)
        last = _run_scenarios(args, skeleton, _sorted_postures(args, skeleton, args.names), load)[
            -1
        ]
        plots.plot_forces(last.pm, last.results, path=args.output, stress=args.stress)
    print(f"wrote {args.output}")
    return 0


def cmd_view(args) -> int:
    from .scene import build_scene

    scenarios, posture, _load = _one_posture(args, "view")
    last = scenarios[-1]
    res = last.results[posture.name]
    if not hasattr(res, "solution"):
        raise res
    scene = build_scene(last.pm, res)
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
