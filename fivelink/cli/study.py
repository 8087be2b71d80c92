"""``fivelink study run STUDY.toml [-o OUT.zarr] [--scheduler ADDR | --workers N]
[--executor NAME]`` and ``fivelink study template``: a study file run into a labelled,
resumable Zarr store."""

from __future__ import annotations

import json
import sys
from pathlib import Path


def cmd_run(args) -> int:
    from ..studies import executor_for, load_study, run_study

    spec = load_study(args.study)
    out = args.output or str(Path(args.study).with_suffix(".zarr"))
    executor = executor_for(args.scheduler, args.workers, args.threads, name=args.executor)
    report = run_study(spec, out, executor=executor, force=args.force,
                       progress=False if args.no_progress else None)  # fmt: skip
    from ..studies.registry import KINDS

    flags = KINDS[spec.kind].flags  # type: ignore[attr-defined]
    counts = {flags[c]: n for c, n in sorted(report.status.items())}
    if args.json:
        from ..schemas import document

        print(json.dumps(document("study-run", {
            "study": spec.name, "store": str(report.path), "executor": report.executor,
            "chunks": report.chunks, "chunks_run": report.chunks_run,
            "samples_run": report.samples_run, "wall_s": report.wall_s, "status": counts,
        }, provenance={"study_file": spec.path, "study_digest": spec.digest}), indent=2))  # fmt: skip
        return 0
    if report.chunks_run == 0:
        print(f"{report.path}: complete ({report.chunks} chunks); nothing to run")
        return 0
    rate = report.samples_run / report.wall_s if report.wall_s > 0 else float("nan")
    print(
        f"{spec.name}: {report.chunks_run} of {report.chunks} chunks, {report.samples_run} samples "
        f"on {report.executor} in {report.wall_s:.1f} s ({rate:.0f} samples/s); "
        f"status: {', '.join(f'{k} {v}' for k, v in counts.items())}"
    )
    print(f"wrote {report.path}  (xarray.open_zarr)")
    return 0


def cmd_solve_motion(args) -> int:
    """``fivelink solve POSTURE --motion FILE [-o OUT.sto|.csv|.zarr]``."""
    from .. import io
    from ..exceptions import InvalidValue
    from ..resources import DEFAULT_MODEL
    from ..studies.motion import frame_table, motion_study, write_frames
    from .args import parse_load, scenarios_of

    if args.friction or getattr(args, "passive", None) or args.angles:
        raise InvalidValue("--motion solves on the batched kernel: no --friction, --passive or --angles")
    if args.json or args.csv:
        raise InvalidValue("--motion writes its frames with -o OUT.sto|OUT.csv|OUT.zarr (or prints CSV without -o)")
    tendons = io.load_tendons(args.tendons)
    labels = [s.label for s in scenarios_of(args, tendons)]
    impaired = {k: v for k, v in (("palsy", args.palsy), ("without", args.without.split(",") if args.without else None),
                                  ("axes", list(args.axis))) if v}  # fmt: skip
    scenarios = [{"label": labels[0]}]
    if impaired:
        scenarios.append({"label": labels[1], **impaired})
    if args.transfer:
        scenarios.append({"label": labels[-1], **impaired, "transfers": list(args.transfer)})
    spec = motion_study(args.motion, args.posture, load_n=parse_load(args.load),
                        criterion=args.criterion, capacity_set=args.pcsa_set,
                        sigma_max=args.sigma_max, scenarios=scenarios,
                        model=args.model if args.model != DEFAULT_MODEL else "",
                        tendons=args.tendons or "", postures_dir=args.postures or "")  # fmt: skip
    if args.output:
        out = write_frames(spec, args.output, force=args.force)
        print(f"wrote {out}")
        return 0
    import csv

    time, cols = frame_table(spec)
    w = csv.writer(sys.stdout, lineterminator="\n")
    w.writerow(["time", *cols])
    for k, t in enumerate(time):
        w.writerow([repr(float(t)), *(repr(float(c[k])) for c in cols.values())])
    return 0


def cmd_template(args) -> int:
    from ..studies import TEMPLATE

    if args.output:
        from ..atomic import check_targets, write_text

        check_targets([Path(args.output)], force=args.force, what="-o")
        write_text(args.output, TEMPLATE)
        print(f"wrote {args.output}")
    else:
        sys.stdout.write(TEMPLATE)
    return 0


def _workers(text: str) -> int:
    from ..exceptions import InvalidValue

    try:
        n = int(text)
    except ValueError:
        raise InvalidValue(f"--workers must be a whole number, got {text!r}") from None
    if not 1 <= n <= 256:
        raise InvalidValue(f"--workers must be from 1 to 256, got {n}")
    return n


def register(sub) -> None:
    """Add ``study`` to the subparsers ``sub``."""
    from .args import Parser

    p = sub.add_parser("study", help="run a study file (postures x loads x what-ifs x samples)")
    ss = p.add_subparsers(dest="study_command", required=True, parser_class=Parser)
    r = ss.add_parser("run", help="run a study file into a Zarr store (resumes a killed run)")
    r.add_argument("study", metavar="STUDY.toml")
    r.add_argument("-o", "--output", default=None, metavar="OUT.zarr",
                   help="results store (default: the study file's name with .zarr)")  # fmt: skip
    where = r.add_mutually_exclusive_group()
    where.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                       help="run on a Dask cluster (the store must be on a shared file system)")  # fmt: skip
    where.add_argument("--workers", type=_workers, default=None, metavar="N",
                       help="run on a Dask LocalCluster of N worker processes (127.0.0.1)")  # fmt: skip
    r.add_argument("--threads", type=int, default=None, help="local: kernel threads")
    r.add_argument("--executor", default=None, metavar="NAME",
                   help="who runs the chunks: local, dask, or one an installed package registers "
                        "(entry points 'fivelink.executors'; default: dask with --scheduler or "
                        "--workers, else local)")  # fmt: skip
    r.add_argument("--force", action="store_true", help="replace an existing store")
    r.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    r.add_argument("--json", action="store_true", help="print the run's summary as JSON")
    r.set_defaults(func=cmd_run)
    t = ss.add_parser("template", help="print a study file that runs as it is")
    t.add_argument("-o", "--output", default=None, metavar="STUDY.toml")
    t.add_argument("--force", action="store_true", help="replace an existing file")
    t.set_defaults(func=cmd_template)
