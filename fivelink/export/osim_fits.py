"""The OpenSim export's fits of the blocks with no closed form (B and F: a sheath's or a
flexor's arc, :func:`.lepton.exact_block`): per block, a polynomial of the hinges it crosses
fitted to fivelink's block length and moment arms (:mod:`.polyfit`), the orders
:data:`ORDERS` in turn until the largest moment-arm error on the test postures is at most
:data:`ARM_TOL_MM` [mm]; cached as JSON keyed by everything a fit depends on (never
unpickled). :mod:`.lepton` writes them into a ``FunctionBasedPath``'s expression."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..paths import PathModel, moment_arms_batch
from ..spec import Tendon
from .polyfit import PolyFit, fit_length

#: Block fits (B, F): samples over the joint ranges (fit, test), the orders tried in turn, the
#: target largest moment-arm error on the test samples [mm].
N_FIT, N_TEST = 4000, 2000
ORDERS = (6, 8, 10, 12)
ARM_TOL_MM = 0.001


def _crossed(arms: np.ndarray, i: int) -> tuple[int, ...]:
    return tuple(j for j in range(5) if np.abs(arms[:, i, j]).max() > 1e-12)


def block_groups(pm: PathModel, t: Tendon) -> list[frozenset[int]]:
    """Per block, the hinges its length depends on: those between the lowest and the highest
    body its nodes sit on (:func:`fivelink.blocks.tendon_nodes`: its control points and any
    points on a hinge axis; hinge k joins body k and body k + 1 in the five-hinge chain)."""
    from ..blocks import tendon_nodes
    from .strands import single_block

    skel = pm.thumb.skeleton
    groups = []
    for k in range(len(t.blocks)):
        idx = [pm.thumb.body_index(n.body) for n in tendon_nodes(skel, single_block(t, k))]
        groups.append(frozenset(range(min(idx), max(idx))))
    return groups


#: Version of the fit cache's format (bump on a change of its JSON layout).
FIT_CACHE_VERSION = 2


def _fit_key(pm: PathModel, seed: int) -> str:
    """Hash of everything a fit depends on: the fitting code, its settings, the skeleton's
    axes and ranges and every tendon's points and blocks (a moved point refits)."""
    import dataclasses
    import hashlib
    import json

    skel = pm.thumb.skeleton
    here = Path(__file__).resolve().parent
    parts = [
        FIT_CACHE_VERSION,
        hashlib.sha256(b"".join((here / f).read_bytes() for f in ("polyfit.py", "osim_fits.py", "lepton.py", "strands.py"))
                       + b"".join(f.read_bytes() for f in sorted((here.parent / "blocks").glob("*.py")))).hexdigest(),
        seed, N_FIT, N_TEST, ORDERS, ARM_TOL_MM,
        [(j.name, j.point.tolist(), j.direction.tolist(), list(j.range)) for j in skel.joints],
        skel.mp_axis_order, skel.cmc_type,
        [(t.name, [(p.name, p.body, p.position.tolist()) for p in t.points],
          [dataclasses.asdict(b) for b in t.blocks]) for t in pm.tendons],
    ]  # fmt: skip
    return hashlib.sha256(json.dumps(parts, default=str).encode()).hexdigest()[:24]


def _fit_cache_file(key: str) -> Path | None:
    """The fit cache file, or None when the cache directory may not be trusted."""
    from ..kernel.build import trusted_cache_dir

    directory, why = trusted_cache_dir()
    return None if why else directory / "osim-fits" / f"{key}.json"


def _read_fits(f: Path) -> dict[str, PolyFit] | None:
    import json

    from ..kernel.build import untrusted

    try:
        if untrusted(f):
            return None
        d = json.loads(f.read_text())
        return {
            name: PolyFit(tuple(int(c) for c in v["coordinates"]), int(v["order"]),
                          np.array(v["coefficients"], dtype=float), float(v["length_rms_mm"]),
                          float(v["arm_max_mm"]), float(v["arm_rms_mm"]))
            for name, v in d.items()
        }  # fmt: skip
    except (OSError, ValueError, KeyError, TypeError):
        return None  # missing or broken: fit again


def _write_fits(f: Path, fits: dict[str, PolyFit]) -> None:
    import json

    from ..atomic import write_text

    doc = {
        name: {"coordinates": list(v.coordinates), "order": v.order,
               "coefficients": v.coefficients.tolist(), "length_rms_mm": v.length_rms_mm,
               "arm_max_mm": v.arm_max_mm, "arm_rms_mm": v.arm_rms_mm}
        for name, v in fits.items()
    }  # fmt: skip
    try:
        f.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        write_text(f, json.dumps(doc))
    except OSError:
        pass  # an unwritable cache only costs the fit next time


def fit_paths(pm: PathModel, *, seed: int = 0) -> dict[str, dict[int, PolyFit]]:
    """The polynomials of the blocks with no exact form (B, F: :func:`.lepton.exact_block`)
    of the muscles a GeometryPath does not hold (:func:`.osim_paths.geometry_path`), muscle ->
    block -> fit, from the cache (JSON keyed by :func:`_fit_key`, never unpickled) when they
    were fitted before."""
    f = _fit_cache_file(_fit_key(pm, seed))
    cached = _read_fits(f) if f is not None else None
    if cached is None:
        cached = _fit_paths(pm, seed=seed)
        if f is not None:
            _write_fits(f, cached)
    out: dict[str, dict[int, PolyFit]] = {}
    for key, fit in cached.items():
        name, k = key.rsplit(":", 1)
        out.setdefault(name, {})[int(k)] = fit
    return out


def _fit_paths(pm: PathModel, *, seed: int = 0) -> dict[str, PolyFit]:
    """Fits keyed ``muscle:block``: each B/F block alone, over the hinges it crosses, the
    orders :data:`ORDERS` in turn until the largest moment-arm error on the test postures is
    at most :data:`ARM_TOL_MM`."""
    from ..paths import compile_paths
    from .lepton import exact_block
    from .osim_paths import geometry_path
    from .strands import single_block

    skel = pm.thumb.skeleton
    rng = np.random.default_rng(seed)
    q_fit = rng.uniform(skel.lower, skel.upper, size=(N_FIT, 5))
    q_test = rng.uniform(skel.lower, skel.upper, size=(N_TEST, 5))
    fits = {}
    for t in pm.tendons:
        if geometry_path(t):
            continue
        for k in range(len(t.blocks)):
            if exact_block(pm.thumb, t, k, "x") is not None:
                continue
            one = compile_paths(pm.thumb, [single_block(t, k)])
            lf, af = moment_arms_batch(one, q_fit)
            lt, at = moment_arms_batch(one, q_test)
            coords = _crossed(af, 0)
            groups = block_groups(one, one.tendons[0])
            best = None
            for order in ORDERS:
                f = fit_length(
                    q_fit, lf[:, 0], af[:, 0], q_test, lt[:, 0], at[:, 0], coords, order, groups
                )
                if best is None or f.arm_max_mm < best.arm_max_mm:
                    best = f
                if f.arm_max_mm <= ARM_TOL_MM:
                    break
            assert best is not None
            fits[f"{t.name}:{k}"] = best
    return fits
