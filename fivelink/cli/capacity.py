"""``fivelink strength`` and ``fivelink force-set``: what the thumb can do under a stress cap."""

from __future__ import annotations

import json

import numpy as np

from .. import io
from ..exceptions import InvalidValue
from ..report.plots import save_figure
from ..report.tables import format_table
from .args import FIGURE_SUFFIXES, add_data_options, check_output_path, compiled_paths, skeleton_of


def _setup(args):
    from ..capacity import DEFAULT_SIGMA_MAX

    skeleton = skeleton_of(args)
    posture = io.load_posture(args.posture, args.postures, skeleton)
    paths = compiled_paths(skeleton, io.load_tendons(args.tendons))
    sigma = DEFAULT_SIGMA_MAX if args.sigma_max is None else args.sigma_max
    return paths, posture, sigma


def cmd_strength(args) -> int:
    from ..capacity import load_norms, max_load
    from ..report import result_to_dict

    paths, posture, sigma = _setup(args)
    st = max_load(paths, posture, sigma_max=sigma, pcsa_set=args.pcsa_set)
    norms = [n for n in load_norms() if n.task == posture.name]
    if args.json:
        doc = {
            "strength_N": st.strength_n,
            "sigma_max_N_per_cm2": sigma,
            "capped": list(st.capped),
            "norms": [
                {
                    "test": n.test,
                    "sex": n.sex,
                    "age_band": n.age_band,
                    "mean_N": n.mean_n,
                    "model_over_norm": st.strength_n / n.mean_n,
                    "source": n.source,
                }
                for n in norms
            ],  # fmt: skip
            **result_to_dict(st.outcome),
        }
        print(json.dumps(doc, indent=2))
        return 0
    print(
        f"{posture.name}: strength {st.strength_n:.1f} N in the load direction with muscle stress "
        f"<= {sigma:g} N/cm^2 (default: 35.4, Synek et al.); at their cap: {', '.join(st.capped) or 'none'}"
    )
    rx = st.outcome.reactions
    print(
        "joint forces at that load [N]: "
        + ", ".join(f"{s.upper()} {np.linalg.norm(r.force):.0f}" for s, r in rx.items())
    )
    if norms:
        rows = [
            [n.test, n.sex, n.age_band, n.mean_n, st.strength_n, st.strength_n / n.mean_n]
            for n in norms
        ]
        print("\nagainst normative pinch strength (measured, not tuned to): " + norms[0].source)
        print(
            format_table(
                ["test", "sex", "age", "norm [N]", "model [N]", "model / norm"],
                rows,
                floatfmt=".2f",
            )
        )
    return 0


def cmd_force_set(args) -> int:
    from ..capacity import force_set, muscle_tip_forces, section, tip_space

    if args.output:
        check_output_path(args.output, FIGURE_SUFFIXES, "-o")
    if not 10 <= args.directions <= 20_000:
        raise InvalidValue(f"--directions must be between 10 and 20000, got {args.directions}")
    paths, posture, sigma = _setup(args)
    space = tip_space(paths, posture, sigma, args.pcsa_set)
    fs = force_set(space, n_dirs=args.directions)
    tips = muscle_tip_forces(space)
    doc = {
        "posture": posture.name,
        "sigma_max_N_per_cm2": sigma,
        "frame": "trapezium (+x volar, +y proximal, +z radial)",
        "vertices_N": fs.vertices.tolist(),
        "volume_N3": fs.volume_n3,
        "dimension": fs.dimension,
        "max_N": fs.max_n,
        "strongest_direction": fs.strongest_direction.tolist(),
        "strongest_N": fs.strongest_n,
        "directions": fs.directions,
        "converged": fs.converged,
        "muscle_tip_force_per_N": {
            t.muscle: {
                "force": t.force_per_n.tolist(),
                "magnitude": t.magnitude,
                "held_moment_Nmm": t.residual_nmm,
            }
            for t in tips
        },
    }
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        d = fs.strongest_direction
        print(
            f"{posture.name}: feasible tip force set with muscle stress <= {sigma:g} N/cm^2: "
            f"{len(fs.vertices)} vertices, volume {fs.volume_n3:.4g} N^3"
            + ("" if fs.dimension == 3 else f" (a {fs.dimension}-D set: no volume)")
            + (
                ""
                if fs.converged
                else "; NOT converged (volume changed > 1 % from N to 2N directions)"
            )
        )
        print(
            format_table(
                ["direction", "max force [N]"],
                [[k, v] for k, v in fs.max_n.items()],
                floatfmt=".1f",
            )
        )
        print(
            f"strongest: {fs.strongest_n:.1f} N toward ({d[0]:+.2f}, {d[1]:+.2f}, {d[2]:+.2f}) (trapezium frame)"
        )
        print("\ntip force of each muscle alone per N of tension, tip held (trapezium frame):")
        heads = [
            "muscle",
            "|F| [N/N]",
            "dir x volar",
            "dir y prox",
            "dir z radial",
            "held moment [N·mm/N]",
        ]
        rows = [[t.muscle, t.magnitude, *t.direction, t.residual_nmm] for t in tips]
        print(format_table(heads, rows, floatfmt=".3f"))
    if args.output:
        from ..report.plots import pyplot

        plt = pyplot()
        fig, axes = plt.subplots(1, 3, figsize=(14, 4.5))
        for ax, (normal, (i, j), title) in zip(axes, (
            ((0, 0, 1), (0, 1), "section z = 0 (volar-proximal plane)"),
            ((0, 1, 0), (0, 2), "section y = 0 (volar-radial plane)"),
            ((1, 0, 0), (1, 2), "section x = 0 (proximal-radial plane)"),
        ), strict=True):  # fmt: skip
            poly = section(space, np.array(normal, float))
            ax.fill(poly[:, i], poly[:, j], alpha=0.4, color="tab:blue")
            ax.plot(0, 0, "k+")
            ax.set_xlabel(f"F{'xyz'[i]} [N]")
            ax.set_ylabel(f"F{'xyz'[j]} [N]")
            ax.set_title(title)
            ax.set_aspect("equal")
        fig.suptitle(f"{posture.name}: tip forces muscles <= {sigma:g} N/cm^2 can balance")
        save_figure(fig, args.output, quiet=args.json)
    return 0


def register(sub) -> None:
    """Add ``strength`` and ``force-set``."""
    for name, func, text in (
        (
            "strength",
            cmd_strength,
            "largest load [N] in the posture's load direction under a stress cap",
        ),
        ("force-set", cmd_force_set, "the polytope of tip forces [N] the muscles can balance"),
    ):
        p = sub.add_parser(name, help=text)
        add_data_options(p)
        p.add_argument("posture", help="posture name or .toml path")
        p.add_argument(
            "--sigma-max",
            type=float,
            default=None,
            help="maximal muscle stress [N/cm^2] (default 35.4)",
        )
        p.add_argument("--json", action="store_true", help="print JSON")
        if name == "force-set":
            p.add_argument(
                "--directions",
                type=int,
                default=300,
                help="support directions (the check doubles them)",
            )
            p.add_argument("-o", "--output", default=None, help="plot of the three sections")
        p.set_defaults(func=func)
