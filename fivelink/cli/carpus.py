"""``fivelink carpus check | simulate | paper``: the carpus model of paper 002."""

from __future__ import annotations

import math

from ..exceptions import InvalidValue
from ..schemas import emit
from .args import check_output_path

#: Longest simulated time [s]: eight times the paper's longest experiment (15 s); 1e9 ran
#: for days without output.
MAX_T_END_S = 120.0


def _model(args):
    import sys

    from ..carpus import build_carpus_model
    from ..carpus.geometry import load_geometry
    from ..carpus.model import _cache_file

    geo = load_geometry(args.geometry)
    pose = getattr(args, "pose", None)
    if pose is not None and pose not in geo.postures:  # before the build (~12 s cold)
        raise InvalidValue(f"--pose: unknown posture {pose!r}; valid: {', '.join(geo.postures)}")
    if not _cache_file(geo).is_file():
        print(
            "building the carpus model (first run for this geometry: ~12 s; cached afterwards)",
            file=sys.stderr,
        )
    return build_carpus_model(geo)


def cmd_carpus(args) -> int:
    if args.what == "simulate":
        from ..carpus.sim import GRAVITY, METHODS

        if args.gravity not in (*GRAVITY, "none"):
            raise InvalidValue(
                f"--gravity: unknown direction {args.gravity!r}; valid: {', '.join(GRAVITY)}, none"
            )
        if args.method not in METHODS:
            raise InvalidValue(f"--method: unknown {args.method!r}; valid: {', '.join(METHODS)}")
        if not (math.isfinite(args.t_end) and 0 < args.t_end <= MAX_T_END_S):
            raise InvalidValue(
                f"--t-end must be a number of seconds in (0, {MAX_T_END_S:g}] (the paper's "
                f"longest experiment simulates 15 s), got {args.t_end}"
            )
    if getattr(args, "html", None):
        check_output_path(args.html, (".html", ".htm"), "--html")
    if getattr(args, "plot", None):
        from .args import FIGURE_SUFFIXES

        check_output_path(args.plot, FIGURE_SUFFIXES, "--plot")
    model = _model(args)
    if args.what == "check":
        from ..carpus import parameter_check
        from ..carpus.model import bundle_lengths
        from ..report.carpus import format_check

        rows = parameter_check(model)
        lengths = bundle_lengths(model)
        if args.json:
            emit("carpus-check", {"postures": rows, "bundles": lengths}, indent=1)
            return 0
        paths = [q for fib in model.fibres for q in fib.paths.values()]
        print(format_check(rows, lengths, model.mass, paths))
        return 0
    if args.what == "paper":
        from ..carpus import run_experiments

        runs = run_experiments(model, progress=args.progress)
        if getattr(args, "markdown", False):
            from ..carpus import parameter_check
            from ..report.carpus import paper_markdown

            print(paper_markdown(parameter_check(model), model.mass, runs))
            return 0
        if args.json:
            emit("carpus-paper", [
                {"experiment": lbl, "paper": list(p), "paper_outcome": seen, **s.to_dict()}
                for lbl, s, p, seen in runs
            ], indent=None)  # fmt: skip
            return 0
        from ..report.carpus import format_paper

        print(format_paper(runs, model.bundles))
        return 0
    from ..carpus import simulate

    s = simulate(
        model,
        posture=args.pose,
        gravity=args.gravity,
        ligaments=not args.no_ligaments,
        t_end=args.t_end,
        method=args.method,
        progress=args.progress,
    )
    if args.html:
        from ..carpus.view import write_carpus_html

        write_carpus_html(model, s, s.fibres, args.html)
    if args.plot:
        from ..report.carpus import plot_simulation

        plot_simulation(model, s, args.plot)
    if args.json:
        d = s.to_dict()
        emit("carpus-simulate", d, indent=None)
        return 0
    from ..report.carpus import format_simulation

    print(format_simulation(s))
    for path, what in ((args.plot, "plot"), (args.html, "page")):
        if path:
            print(f"wrote {path} ({what})")
    return 0


def register(sub) -> None:
    """Add ``carpus`` to the subparsers ``sub`` (without importing the carpus package: the
    gravity and method names are checked by :func:`cmd_carpus` against its registries)."""
    from .args import Parser

    p = sub.add_parser("carpus", help="the carpus model (paper 002): check | simulate | paper")
    cs = p.add_subparsers(dest="what", required=True, parser_class=Parser)
    pc = cs.add_parser("check", help="net force and moment on the scaphoid at each imaged posture")
    pp = cs.add_parser("paper", help="the paper's experiments 2-4 against its figures")
    pp.add_argument(
        "--markdown",
        action="store_true",
        help="print the README's table (experiment 1 and 2-4 against the paper)",
    )
    ps = cs.add_parser("simulate", help="release the scaphoid at a posture under gravity")
    ps.add_argument(
        "--pose",
        default="neutral",
        help="the start posture (default neutral; see `fivelink carpus check`)",
    )
    ps.add_argument(
        "--gravity",
        default="palmar",
        metavar="{palmar,dorsal,radial,ulnar,distal,proximal,none}",
        help="the weight's direction in the carpus (default palmar)",
    )
    ps.add_argument(
        "--no-ligaments",
        action="store_true",
        help="without the ligament fibres (the paper's experiments 2 and 3)",
    )
    ps.add_argument("--t-end", type=float, default=6.0, help="simulated time [s] (default 6)")
    ps.add_argument(
        "--method",
        default="bdf",
        metavar="{bdf,euler}",
        help="bdf (stiff, error-controlled; default) or euler (the paper's)",
    )
    ps.add_argument("--html", default=None, metavar="FILE", help="the animated page")
    ps.add_argument(
        "--plot", default=None, metavar="FILE", help="motion against time (PNG, SVG or PDF)"
    )
    for q in (pc, pp, ps):
        q.add_argument(
            "--geometry",
            default=None,
            metavar="DIR",
            help="a geometry directory (geometry.toml + meshes; default: the myo-sim carpus)",
        )
        q.add_argument("--json", action="store_true", help="print JSON")
        q.add_argument("--progress", action="store_true", help="a progress bar on stderr")
        q.set_defaults(func=cmd_carpus)
