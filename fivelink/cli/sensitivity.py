"""``fivelink sensitivity``: Monte Carlo over the uncertain geometry, on the batched kernel."""

from __future__ import annotations

from pathlib import Path

from .. import io
from ..exceptions import InvalidValue
from .args import (
    add_criterion_option,
    add_data_options,
    add_posture_options,
    check_output_path,
    parse_load,
    scenarios_of,
    skeleton_of,
)


def cmd_sensitivity(args) -> int:
    from ..atomic import check_targets
    from ..jsonout import json_text
    from ..sensitivity import (
        default_spreads,
        format_sensitivity,
        parse_vary,
        run_sensitivity,
        save,
        summarize,
    )
    from ..sensitivity.report import check_save_format
    from ..study import compile_scenario

    if args.samples < 1 or args.samples > 10_000_000:
        raise InvalidValue(f"--samples must be between 1 and 10000000, got {args.samples}")
    if args.save and Path(args.save).suffix.lower() == ".zarr":  # a store is a directory
        from ..sensitivity.dataset import check_store_target

        check_store_target(Path(args.save), force=args.force)
    elif args.save:  # before the runs: the path, its format, and no silent overwrite
        check_output_path(args.save, (".nc", ".zarr", ".parquet"), "--save")
        check_save_format(args.save)
        check_targets([Path(args.save)], force=args.force, what="--save")
    skeleton = skeleton_of(args)
    load = parse_load(args.load)
    posture = io.load_posture(args.posture, args.postures, skeleton)
    tendons = io.load_tendons(args.tendons)
    scenarios = scenarios_of(args, tendons)  # the same what-if rules as solve and report
    spreads = parse_vary(args.vary, default_spreads(tuple(tendons)))
    cases = [(sc, compile_scenario(sc, skeleton, tendons)) for sc in scenarios]
    result = run_sensitivity(
        cases,
        posture,
        spreads,
        samples=args.samples,
        seed=args.seed,
        load_n=load,
        sampling=args.sampling,
    )
    doc = summarize(result)
    if args.save:
        save(result, doc, args.save)
    if args.json:
        from ..problem import paths_provenance
        from ..schemas import emit

        text = json_text(doc, indent=None)  # one line: a summary is long
        emit("sensitivity", None, text=text, provenance=paths_provenance(cases[0][1]))
    else:
        print(format_sensitivity(doc))
    if args.save and not args.json:
        print(f"wrote {args.save}")
    return 0


def register(sub) -> None:
    """Add ``sensitivity`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "sensitivity", help="Monte Carlo over axes, tendon points, PCSA, angles, load direction"
    )
    add_data_options(p)
    add_posture_options(p, required=True)
    p.add_argument("--samples", type=int, default=10_000, help="model evaluations")
    p.add_argument("--seed", type=int, default=0, help="random seed (same seed, same numbers)")
    p.add_argument("--sampling", choices=("sobol", "random"), default="sobol",
                   help="Saltelli base matrices: scrambled Sobol' points or pseudo-random")  # fmt: skip
    p.add_argument(
        "--vary",
        default=None,
        help="override spreads: none, or axes=2mm/5deg,points=1mm,pcsa=20%%,angles=10deg,load=5deg",
    )
    p.add_argument("--load", default="10", help="load magnitude [N]")
    add_criterion_option(p, quadratic_only=True)
    p.add_argument("--without", default=None, help="paralysed muscles: FPL,APB")
    p.add_argument("--palsy", default=None, help="nerve-palsy preset: low-median, ulnar, radial")
    p.add_argument(
        "--transfer", action="append", default=[], metavar="FILE", help="tendon transfer"
    )
    p.add_argument(
        "--save", default=None, metavar="FILE",
        help="every sample, labelled (xarray): FILE.zarr or FILE.nc; flat: FILE.parquet"
    )
    p.add_argument("--force", action="store_true", help="replace an existing --save file")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_sensitivity)
