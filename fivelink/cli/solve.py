"""Commands that solve: ``solve`` (one posture), ``report`` (Tables 1-3) and
``compare-paper``."""

from __future__ import annotations

import sys

from ..exceptions import InvalidValue
from ..schemas import emit
from .args import (
    add_data_options,
    add_friction_option,
    add_passive_option,
    add_posture_options,
    add_solve_options,
    one_posture,
    parse_load,
    run_study,
    skeleton_of,
    sorted_postures,
)


def cmd_solve(args) -> int:
    """One rule for every format: a what-if reports each scenario (one that cannot be balanced
    says so) and exits 0; a plain solve that cannot be balanced is an error (exit 1)."""
    if args.motion:
        from .study import cmd_solve_motion

        return cmd_solve_motion(args)
    # each command imports only the presentation it prints (a solve not the paper's tables)
    study, posture, load = one_posture(args, "solve")
    if len(study.scenarios) > 1:
        from ..report import format_scenarios, study_to_csv, study_to_dict

        if args.json:
            emit("study", study_to_dict(study))
        elif args.csv:
            sys.stdout.write(study_to_csv(study))
        else:
            print(format_scenarios(study, load))
        return 0
    res = study.of(-1)[posture.name].raise_for_status()
    from ..report import format_result, result_to_csv, result_to_dict

    if args.json:
        emit("solve", result_to_dict(res))
    elif args.csv:
        sys.stdout.write(result_to_csv(res))
    else:
        print(format_result(res))
    return 0


def cmd_report(args) -> int:
    from ..report import format_report, format_scenarios, study_to_csv, study_to_dict

    skeleton = skeleton_of(args)
    load = parse_load(args.load)
    study = run_study(args, skeleton, sorted_postures(args, skeleton), load)
    if args.json:
        emit("study", study_to_dict(study))
    elif args.csv:
        sys.stdout.write(study_to_csv(study))
    elif len(study.scenarios) > 1:
        print(format_scenarios(study, load))
    else:
        print(format_report(study.of(0), load))
    return 0


def cmd_compare(args) -> int:
    from ..report import compare_paper, format_comparison

    skeleton = skeleton_of(args)
    load = parse_load(args.load)
    if load <= 0:
        raise InvalidValue("compare-paper scales the paper's 10 N values: give --load > 0")
    postures = sorted_postures(args, skeleton)
    study = run_study(args, skeleton, postures, load)
    comparison = compare_paper(study.of(-1), load)
    from ..capacity.strength import strength_table
    from ..report.validation import format_validation, validate, validation_markdown

    settings = study.scenarios[-1].settings
    by_name = {p.name: p for p in postures}
    v = validate(
        study.of(-1), by_name, load, comparison.paper, comparison.threshold_n, settings=settings
    )
    if args.markdown:
        print(validation_markdown(v))
        return 0
    print(format_comparison(comparison))
    print("\n" + format_validation(v))

    print("\n" + strength_table(study.of(-1)[postures[0].name].paths, by_name))
    return 0


def _register_solve(sub) -> None:
    p = sub.add_parser("solve", help="muscle forces [N] and joint reactions of one posture")
    add_data_options(p)
    add_posture_options(p, required=True)
    add_solve_options(p)
    add_friction_option(p)
    add_passive_option(p)
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="print JSON")
    fmt.add_argument("--csv", action="store_true", help="print CSV")
    p.add_argument("--motion", default=None, metavar="FILE",
                   help="solve every frame of a motion (.mot, .sto, .csv); POSTURE gives the load")  # fmt: skip
    p.add_argument("-o", "--output", default=None, metavar="OUT",
                   help="with --motion: per-frame results, .sto, .csv or .zarr (Dataset)")  # fmt: skip
    p.add_argument("--force", action="store_true", help="replace an existing -o file")
    p.set_defaults(func=cmd_solve)


def _register_report(sub) -> None:
    p = sub.add_parser("report", help="Tables 1-3 of the paper for the four postures")
    add_data_options(p)
    add_solve_options(p)
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="print JSON (every scenario and posture)")
    fmt.add_argument("--csv", action="store_true", help="print long-format CSV")
    p.set_defaults(func=cmd_report)


def _register_compare(sub) -> None:
    p = sub.add_parser(
        "compare-paper", help="our Tables 1-3 next to the paper's, with the recruitment check"
    )
    add_data_options(p)
    add_solve_options(p)
    p.add_argument(
        "--markdown", action="store_true", help="print the validation table as Markdown (the docs')"
    )
    p.set_defaults(func=cmd_compare)


#: Each command's registration: a command line registers only its own command (the solve
#: group's three parsers cost 1.7 ms, ``solve``'s alone 0.7 ms).
COMMANDS = {
    "solve": _register_solve,
    "report": _register_report,
    "compare-paper": _register_compare,
}


def register(sub) -> None:
    """Add the solving commands to the subparsers ``sub``."""
    for add in COMMANDS.values():
        add(sub)
