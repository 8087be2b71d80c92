"""``fivelink export osim`` (the model as an OpenSim .osim file) and ``fivelink export
osim-setup POSTURE`` (coordinates, load, static optimization and joint reaction setups)."""

from __future__ import annotations

from pathlib import Path

from .. import io
from ..exceptions import InvalidValue
from .args import (
    add_data_options,
    add_posture_options,
    check_output_path,
    compiled_paths,
    parse_load,
    posture_q,
    skeleton_of,
)


def cmd_export(args) -> int:
    """Every input and every target is checked before the model is fitted; the files are then
    written as one change (:func:`fivelink.atomic.write_files`): a failing command leaves no
    file changed."""
    from ..atomic import check_targets, write_files
    from ..export import export_osim
    from ..export.osim import check_exportable, mesh_files
    from ..export.osim_setup import SETUP_FILES, osim_setup_files

    skeleton = skeleton_of(args)
    check_exportable(skeleton)
    if args.what == "osim":
        check_output_path(args.output, (".osim",), "-o")
        model = Path(args.output)
        targets = [model, *(model.parent / m for m in mesh_files(skeleton))]
        check_targets(targets, force=args.force, what=f"-o '{args.output}'")
        pm = compiled_paths(skeleton, io.load_tendons(args.tendons))
        exp = export_osim(pm, pcsa_set=args.pcsa_set, paths=args.paths, actuators=args.actuators)
        files = write_files(exp.files(model))
        print(exp.fit_report())
        extra = f" and {len(files) - 1} bone meshes in {files[1].parent}" if len(files) > 1 else ""
        print(f"wrote {args.output}{extra}")
        return 0
    out = Path(args.output)
    if out.exists() and not out.is_dir():
        raise InvalidValue(f"-o '{args.output}' is a file; give a directory")
    if not out.parent.is_dir():
        raise InvalidValue(f"-o '{args.output}': directory '{out.parent}' does not exist")
    load = parse_load(args.load)
    _name, posture, q = posture_q(args, skeleton)
    assert posture is not None  # the positional posture is required
    model = out / "thumb.osim"
    targets = [model, *(out / m for m in mesh_files(skeleton))]
    targets += [out / f for f in SETUP_FILES]
    check_targets(targets, force=args.force, what=f"-o '{args.output}'")
    pm = compiled_paths(skeleton, io.load_tendons(args.tendons))
    setup = osim_setup_files(pm, posture, q=q, load_n=load)
    exp = export_osim(pm, pcsa_set=args.pcsa_set, paths=args.paths, actuators=args.actuators)
    files = write_files({**exp.files(model), **{out / n: data for n, data in setup.items()}})
    print(exp.fit_report())
    print(f"wrote {model}, " + ", ".join(str(f) for f in files if f.parent == out and f != model))
    print(
        f"run in {out}: opensim-cmd run-tool setup_so.xml, then opensim-cmd run-tool "
        "setup_jr.xml (joint reactions from the forces static optimization wrote)"
    )
    return 0


def register(sub) -> None:
    """Add ``export`` to the subparsers ``sub``."""
    from .args import Parser

    p = sub.add_parser("export", help="write the model for other tools: osim | osim-setup | mjcf")
    ex = p.add_subparsers(dest="what", required=True, parser_class=Parser)
    po = ex.add_parser("osim", help="the thumb as an OpenSim 4 model (.osim)")
    add_data_options(po)
    _paths_option(po)
    po.add_argument("-o", "--output", default="thumb.osim", help="output .osim file")
    _force_option(po)
    po.set_defaults(func=cmd_export)
    ps = ex.add_parser(
        "osim-setup",
        help="a posture's coordinates, load and static optimization / joint reaction setups",
    )
    add_data_options(ps)
    _paths_option(ps)
    add_posture_options(ps, required=True)
    ps.add_argument("--load", default="10", help="load [N]")
    ps.add_argument("-o", "--output", required=True, help="output directory")
    _force_option(ps)
    ps.set_defaults(func=cmd_export)
    from .export_mjcf import register_mjcf

    register_mjcf(ex)


def _paths_option(p) -> None:
    from ..blocks import BLOCK_KINDS
    from ..export.osim import PATH_MODES
    from ..export.osim_muscles import ACTUATOR_MODES

    def letters(kinds) -> str:
        return ", ".join(k.kind for k in kinds)

    kinds = list(BLOCK_KINDS.values())
    p.add_argument(
        "--paths",
        choices=PATH_MODES,
        default=PATH_MODES[0],
        help=f"muscles with a block other than {letters(k for k in kinds if k.geometry_path)} "
        "(those are exact geometry paths): function (function-based: "
        f"{letters(k for k in kinds if k.lepton)} blocks in closed form, "
        f"{letters(k for k in kinds if not k.lepton)} fitted; fivelink's moment arms; "
        "OpenSim's joint reactions then omit their compression) or points (straight segments "
        "through the control points; reactions include compression)",
    )
    p.add_argument(
        "--actuators",
        choices=ACTUATOR_MODES,
        default=ACTUATOR_MODES[0],
        help="muscles: Millard2012EquilibriumMuscle (rigid tendon, cited architecture, "
        "maximal force from --capacity) or path (ideal PathActuators)",
    )


def _force_option(p) -> None:
    p.add_argument("--force", action="store_true", help="replace files the export would overwrite")
