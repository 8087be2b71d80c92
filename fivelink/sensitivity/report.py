"""The sensitivity report: JSON (stable keys), text tables, and the saved samples (NetCDF,
which xarray opens directly; ``.parquet`` too when pyarrow is installed)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..atomic import replacing
from ..exceptions import DataFileError, InvalidValue
from ..jsonout import json_text
from ..report.tables import format_table
from ..spec import SURFACE_NAMES
from . import stats
from .run import Sensitivity, outputs
from .spreads import GROUPS


def _normal_ranks(values: np.ndarray) -> np.ndarray:
    """Ranks of the finite values scaled to (0, 1) (NaN stays NaN): forces near the edge of
    balance have tails so heavy (10^4 N) that variance-based indices of the raw values are
    noise; the indices are those of the output's ranks."""
    out = np.full(values.shape, np.nan)
    ok = np.isfinite(values)
    _, inverse, counts = np.unique(values[ok], return_inverse=True, return_counts=True)
    mid = np.cumsum(counts) - 0.5 * counts  # tied values (a silent muscle's zeros) share a rank
    out[ok] = mid[inverse] / max(ok.sum(), 1)
    return out


#: Bootstrap resamples of the Sobol indices' confidence intervals, and their level.
BOOTSTRAP_RESAMPLES, CI_LEVEL = 100, 0.95


def indices(
    result: Sensitivity, name: str, values: np.ndarray, counts: np.ndarray | None = None
) -> dict[str, dict]:
    """Input group -> {"first", "total", "first_ci", "total_ci"} (Sobol, of the output's
    ranks; 95 % bootstrap intervals over the base rows, ``counts`` from
    :func:`stats.bootstrap_counts`) or {"rank_r2"}."""
    if result.sobol:
        values = _normal_ranks(values)
        fa, fb = values[result.design == 0], values[result.design == 1]
        fab = [values[result.design == 2 + i] for i in range(len(result.groups))]
        if counts is None:
            counts = stats.bootstrap_counts(len(fa), BOOTSTRAP_RESAMPLES, result.seed)
        ci = stats.sobol_ci(fa, fb, fab, counts, CI_LEVEL)
        return {
            g: {"first": f, "total": t, "first_ci": list(c[0]), "total_ci": list(c[1])}
            for g, (f, t), c in zip(result.groups, stats.sobol(fa, fb, fab), ci, strict=True)
        }
    rows = result.stat_rows
    shares = stats.rank_shares(values[rows], {g: result.z[g][rows] for g in result.groups})
    return {g: {"rank_r2": v} for g, v in shares.items()}


def _restoration(result: Sensitivity) -> dict:
    """Per what-if scenario: the criterion cost relative to the intact thumb, and (for a
    third, repaired scenario) the share of the impairment's cost it restores, per sample.
    A ratio with a zero denominator (no load: every cost is 0) is undefined (NaN, JSON null)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return _restoration_ratios(result)


def _restoration_ratios(result: Sensitivity) -> dict:
    rows = result.stat_rows
    j0 = result.runs[0].objective[rows]
    out = {}
    for run in result.runs[1:]:
        j = run.objective[rows]
        out[run.scenario] = {
            "cost_ratio": stats.summary(j / j0),
            "unbalanced_share": float(np.mean(~np.isfinite(j))),
        }
    if len(result.runs) >= 3:
        j1, j2 = result.runs[1].objective[rows], result.runs[2].objective[rows]
        share = (j1 - j2) / (j1 - j0)
        out[result.runs[2].scenario]["restoration_share"] = stats.summary(share)
        out[result.runs[2].scenario]["restores_balance_share"] = float(
            np.mean(~np.isfinite(j1) & np.isfinite(j2))
        )
    return out


def summarize(result: Sensitivity) -> dict:
    """The JSON document of ``fivelink sensitivity --json``."""
    run = result.runs[0]
    rows = result.stat_rows
    outs = outputs(run)
    doc_out: dict = {"muscles": {}, "reactions": {s: {} for s in SURFACE_NAMES}}
    idx: dict = {}
    conv = []
    n_base = int(np.sum(result.design == 0))
    counts = stats.bootstrap_counts(n_base, BOOTSTRAP_RESAMPLES, result.seed) if result.sobol else None
    for name, values in outs.items():
        summ = stats.summary(values[rows])
        parts = name.split("/")
        if parts[0] == "muscles":
            doc_out["muscles"][parts[1]] = summ
        else:
            doc_out["reactions"][parts[1]][parts[2]] = summ
        idx[name] = indices(result, name, values, counts)
        if np.isfinite(values[rows]).sum() > 0 and np.nanmean(values[rows]) > 1e-6:
            conv.append(stats.converged_at(values[rows]))
    converged = None if not conv or any(c is None for c in conv) else max(int(c) for c in conv if c)
    return {
        "posture": result.posture,
        "load_N": result.load_n,
        "samples": int(len(result.design)),
        "independent_samples": int(rows.sum()),
        "seed": result.seed,
        "vary": result.spreads.to_dict(),
        "groups": list(result.groups),
        "method": "sobol of the output ranks (Saltelli 2010 first order, Jansen total; "
        f"{100 * CI_LEVEL:g} % bootstrap intervals, {BOOTSTRAP_RESAMPLES} resamples)"
        if result.sobol
        else "rank regression R^2",
        "sampling": result.sampling,
        "interrupted": result.interrupted,
        "infeasible_share": float(np.mean(run.status[rows] == 1)),
        "invalid_geometry_share": float(np.mean(run.status[rows] == 4)),
        "unsolved_share": float(np.mean(~np.isin(run.status[rows], (0, 1, 4)))),
        "failing_hinges": result.failing,
        "outputs": doc_out,
        "indices": idx,
        "converged_at": converged,
        "scenarios": _restoration(result),
    }


def format_sensitivity(doc: dict) -> str:
    """Text tables of a summary."""
    out = [
        f"Sensitivity of {doc['posture']} at {doc['load_N']:g} N: {doc['samples']} evaluations "
        f"({doc['independent_samples']} independent samples), seed {doc['seed']}, "
        f"varied: {', '.join(doc['groups']) or 'nothing'}; indices: {doc['method']}"
        + ("; INTERRUPTED: partial design" if doc["interrupted"] else ""),
    ]
    for g in GROUPS:
        out.append(f"  {g}: {doc['vary']['sources'].get(g, '')}")
    share = doc["infeasible_share"]
    out.append(
        f"cannot be balanced: {100 * share:.1f} % of samples; no valid tendon geometry: "
        f"{100 * doc['invalid_geometry_share']:.1f} %; not solved by the kernel: "
        f"{100 * doc['unsolved_share']:.2f} %"
        + (
            "; worst-balanced hinge: "
            + ", ".join(f"{k} {v}" for k, v in doc["failing_hinges"].items())
            if doc["failing_hinges"]
            else ""
        )
    )
    key = "total" if doc["method"].startswith("sobol") else "rank_r2"
    heads = [
        "output",
        "q05",
        "q50",
        "q95",
        "mean",
        "CoV",
        *(f"{g} {key[:5]}" for g in doc["groups"]),
    ]

    def row(label, name, s):
        ix = doc["indices"][name]
        return [
            label,
            s["q05"],
            s["q50"],
            s["q95"],
            s["mean"],
            s["cov"],
            *(ix[g][key] for g in doc["groups"]),
        ]

    rows = [row(f"{m} [N]", f"muscles/{m}", s) for m, s in doc["outputs"]["muscles"].items()]
    for surf, outs in doc["outputs"]["reactions"].items():
        for q, s in outs.items():
            unit = "N·mm" if q.endswith("Nmm") else "N"
            rows.append(
                row(f"{surf.upper()} {q.rsplit('_', 1)[0]} [{unit}]", f"reactions/{surf}/{q}", s)
            )
    out += ["", format_table(heads, rows, floatfmt=".2f")]
    conv = doc["converged_at"]
    out.append(
        ""
        if conv is None
        else f"\nconverged: mean and CoV of every output within 1 % over the last 20 % from {conv} samples on"
    )
    if conv is None:
        out.append(
            "not converged: some mean or CoV still changes by more than 1 % over the last 20 %"
        )
    for label, sc in doc["scenarios"].items():
        c = sc["cost_ratio"]
        line = f"{label}: criterion cost / intact q05 {c['q05']:.2f}, q50 {c['q50']:.2f}, q95 {c['q95']:.2f}; unbalanced in {100 * sc['unbalanced_share']:.1f} %"
        if "restoration_share" in sc:
            r = sc["restoration_share"]
            line += f"; restores q05 {100 * r['q05']:.0f} %, q50 {100 * r['q50']:.0f} %, q95 {100 * r['q95']:.0f} % of the cost"
        out.append(line)
    return "\n".join(out)


def check_save_format(path) -> None:
    """Before the runs: ``path`` is a .zarr store or .nc file, or a .parquet file and pyarrow
    is installed."""
    p = Path(path)
    if p.suffix.lower() == ".parquet":
        try:
            import pyarrow  # noqa: F401
            import pyarrow.parquet  # noqa: F401
        except ImportError:
            raise InvalidValue(
                "--save FILE.parquet needs pyarrow (pip install pyarrow); or use .zarr or .nc"
            ) from None
    elif p.suffix.lower() not in (".nc", ".zarr"):
        raise InvalidValue(f"--save '{path}': use a .zarr (Zarr), .nc (NetCDF) or .parquet file")


def save(result: Sensitivity, doc: dict, path: str) -> Path:
    """Every evaluation's inputs and outputs, the seed and the spreads: the labelled Dataset
    of :mod:`fivelink.sensitivity.dataset` as Zarr (``.zarr``) or NetCDF (``.nc``), or flat
    columns as Parquet (``.parquet``, needs pyarrow). Written atomically: interrupted or on a
    full disk, the old file stays as it was and no partial file is left."""
    p = Path(path)
    check_save_format(p)
    if p.suffix.lower() in (".nc", ".zarr"):
        from .dataset import save_dataset, to_dataset

        return save_dataset(to_dataset(result, doc, json_text(doc, indent=None)), p)
    run = result.runs[0]
    columns: dict[str, np.ndarray] = {
        "design": result.design.astype(np.int32),
        "status": run.status.astype(np.int32),
    }
    for j in range(5):
        columns[f"q{j}_rad"] = result.q[:, j]
    for i, m in enumerate(run.muscles):
        columns[f"force_{m}_N"] = run.forces_N[:, i]
        columns[f"pcsa_{m}_m2"] = result.pcsa[:, i]
    for s, name in enumerate(SURFACE_NAMES):
        for a, axis in enumerate("xyz"):
            columns[f"{name}_force_{axis}_N"] = run.reaction_forces_N[:, s, a]
            columns[f"{name}_moment_{axis}_Nmm"] = run.reaction_moments_Nmm[:, s, a]
    for g, z in result.z.items():
        for k in range(z.shape[1]):
            columns[f"z_{g}_{k}"] = z[:, k]
    for k in range(result.geometry.shape[1]):
        columns[f"p{k}_m"] = result.geometry[:, k]
    attrs = {"seed": result.seed, "posture": result.posture, "load_N": result.load_n,
             "summary_json": json_text(doc, indent=None), "spreads_json": json.dumps(result.spreads.to_dict())}  # fmt: skip
    if p.suffix.lower() == ".nc":
        from scipy.io import netcdf_file

        with replacing(p) as tmp, netcdf_file(tmp, "w") as nc:
            nc.createDimension("sample", len(result.design))
            for key, value in attrs.items():
                setattr(nc, key, value)
            for name, values in columns.items():
                var = nc.createVariable(
                    name, values.dtype.char if values.dtype.kind == "i" else "d", ("sample",)
                )
                var[:] = values
        return p
    if p.suffix.lower() == ".parquet":
        check_save_format(p)
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.table(columns).replace_schema_metadata({k: str(v) for k, v in attrs.items()})
        with replacing(p) as tmp:
            pq.write_table(table, tmp)
        return p
    raise InvalidValue(f"--save '{path}': use a .nc (NetCDF) or .parquet file")


def _nan_for_null(pairs) -> dict:
    """JSON object pairs with null (an undefined statistic, :func:`fivelink.jsonout.json_text`) read as NaN, as
    :func:`summarize` made it."""
    return {k: (np.nan if v is None else v) for k, v in pairs}


def _is_labelled(path: str) -> bool:
    """A NetCDF file of the labelled layout (it has a ``force`` variable)."""
    from scipy.io import netcdf_file

    try:
        with netcdf_file(path, "r", mmap=False) as nc:
            return "force" in nc.variables
    except Exception:  # noqa: BLE001 - the reader below reports the file's problem
        return False


#: Columns every saved file has.
REQUIRED_COLUMNS = ("design", "status")


def load_saved(path: str) -> dict:
    """A saved NetCDF file or Zarr store: {"columns": {name: array}, "summary": dict, "seed",
    ...}. A file that is not one, or not whole (truncated), is a :class:`DataFileError`
    naming it."""
    from scipy.io import netcdf_file

    from .dataset import columns as labelled_columns
    from .dataset import open_saved

    try:
        if Path(path).is_dir() or _is_labelled(path):
            ds = open_saved(path)
            attrs = {k: v for k, v in ds.attrs.items()}
            summary = json.loads(attrs["summary_json"], object_pairs_hook=_nan_for_null)
            return {"columns": labelled_columns(ds), "summary": summary, **attrs}
    except FileNotFoundError as exc:
        raise DataFileError(path, f"no such file ({exc.strerror})") from None
    except Exception as exc:  # noqa: BLE001 - xarray and zarr fail in many ways on a bad file
        raise DataFileError(
            path, f"not a whole fivelink sensitivity file ({type(exc).__name__}: {exc})"
        ) from None
    try:
        with netcdf_file(path, "r", mmap=False) as nc:
            columns = {k: np.array(v[:]) for k, v in nc.variables.items()}
            attrs = {
                k: (v.decode() if isinstance(v, bytes) else v) for k, v in nc._attributes.items()
            }
        summary = json.loads(attrs["summary_json"], object_pairs_hook=_nan_for_null)
    except FileNotFoundError as exc:
        raise DataFileError(path, f"no such file ({exc.strerror})") from None
    except Exception as exc:  # noqa: BLE001 - scipy's reader fails in many ways on a bad file
        raise DataFileError(
            path, f"not a whole fivelink sensitivity file ({type(exc).__name__}: {exc})"
        ) from None
    lengths = {len(v) for v in columns.values()}
    missing = [c for c in REQUIRED_COLUMNS if c not in columns]
    if missing or len(lengths) != 1:
        raise DataFileError(
            path,
            f"not a whole fivelink sensitivity file (columns {missing or 'of unequal length'})",
        )
    return {"columns": columns, "summary": summary, **attrs}
