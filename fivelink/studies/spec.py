"""The study file: what a study computes, read from TOML into frozen, picklable data.

A study names its postures (or a motion file whose frames are the postures), the loads [N],
the what-if scenarios, the criteria, the capacity sets and the Monte Carlo spreads and sample
count; ``kind`` picks the task kind (:data:`fivelink.studies.kinds.KINDS`). Everything here is
plain data (strings, numbers, tuples): a worker receives the :class:`StudySpec` and rebuilds
the model and its compiled engine from the files it names and the shared compile cache.
``fivelink study template`` prints :data:`TEMPLATE`, a file that runs as it is.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

from ..criteria import CRITERIA
from ..exceptions import DataFileError
from ..io.toml import Table, read_toml
from ..spec import PCSA_SETS

#: Monte Carlo samplers (:mod:`fivelink.studies.sampling`).
SAMPLERS = ("sobol", "random")
#: Largest sample count a study file may ask for.
MAX_SAMPLES = 100_000_000

TEMPLATE = """\
# A fivelink study: `fivelink study run THIS.toml -o OUT.zarr [--workers N | --scheduler ADDR]`.
# Units: loads in N; spreads as in `fivelink sensitivity --vary`. Relative paths are relative
# to this file.
name = "key-pinch-population"
kind = "statics"                  # statics (the batched kernel); cmc, carpus: simulations
postures = ["key-pinch"]          # names (postures/) or files; or: motion = "trial.mot"
# motion_load = "key-pinch"       # with motion: the posture whose [load] table is applied
loads_N = [10.0]
criteria = ["squared-stress"]     # quadratic criteria (squared-stress, squared-force, ...)
capacity_set = "mobl"             # the PCSA set (per scenario: capacity_set = ...)

[[scenarios]]
label = "intact"

[[scenarios]]
label = "low-median palsy"
palsy = "low-median"

[[scenarios]]
label = "ulnar palsy"
palsy = "ulnar"

[[scenarios]]
label = "without FPL"
without = ["FPL"]

[monte_carlo]
samples = 4096                    # 0: the nominal model only
seed = 0
sampling = "sobol"                # sobol (scrambled, scipy.stats.qmc) or random
vary = "default"                  # default spreads (fivelink/data/spreads.toml), none, or
                                  # axes=2mm/5deg,points=1mm,pcsa=20%,angles=10deg,load=5deg
chunk_samples = 0                 # 0: chosen so a chunk's outputs stay under 48 MiB
"""


@dataclass(frozen=True)
class ScenarioSpec:
    """One what-if scenario of the study file (resolved into a
    :class:`fivelink.study.Scenario` by the worker).

    Attributes:
        label: Coordinate label of the scenario.
        palsy: Nerve-palsy preset (:func:`fivelink.io.palsies`) or "".
        without: Paralysed muscles.
        transfers: Transfer files (absolute paths) or shipped names.
        axes: Hinge-axis edits, ``fivelink solve --axis`` syntax.
        capacity_set: The PCSA set.
        sigma_max: Maximum muscle stress [N/cm^2], or None.
    """

    label: str
    palsy: str = ""
    without: tuple[str, ...] = ()
    transfers: tuple[str, ...] = ()
    axes: tuple[str, ...] = ()
    capacity_set: str = PCSA_SETS[0]
    sigma_max: float | None = None

    @property
    def model_key(self) -> tuple:
        """Scenarios with the same key share one compiled model (and its input draws)."""
        return (self.transfers, self.axes)


@dataclass(frozen=True)
class MonteCarlo:
    """The Monte Carlo part: ``samples`` draws of the spreads ``vary``."""

    samples: int = 0
    seed: int = 0
    sampling: str = "sobol"
    vary: str = "default"
    chunk_samples: int = 0


@dataclass(frozen=True)
class StudySpec:
    """A whole study file. ``text`` is the file itself (it goes into the results' attributes)."""

    name: str
    kind: str
    path: str
    text: str
    postures: tuple[str, ...] = ()
    motion: str = ""
    motion_load: str = ""
    loads_N: tuple[float, ...] = (10.0,)
    criteria: tuple[str, ...] = ("squared-stress",)
    scenarios: tuple[ScenarioSpec, ...] = (ScenarioSpec("intact"),)
    monte_carlo: MonteCarlo = field(default_factory=MonteCarlo)
    model: str = ""
    tendons: str = ""
    postures_dir: str = ""
    retry_unconverged: bool = False
    options: tuple[tuple[str, object], ...] = ()  # kind-specific keys (simulations)

    @property
    def digest(self) -> str:
        """Hash of the file's text: a store written for another study is refused."""
        return hashlib.sha256(self.text.encode()).hexdigest()[:16]


def _resolve(base: Path, value: str) -> str:
    """A path relative to the study file, when it names an existing file there."""
    p = (base / value).resolve()
    return str(p) if p.exists() else value


_TOP_KEYS = {
    "name", "kind", "postures", "motion", "motion_load", "loads_N", "criteria", "capacity_set",
    "scenarios", "monte_carlo", "model", "tendons", "postures_dir", "retry_unconverged",
    "simulation",
}  # fmt: skip
_SCENARIO_KEYS = {"label", "palsy", "without", "transfers", "axes", "capacity_set",
                  "sigma_max_N_per_cm2"}  # fmt: skip
_MC_KEYS = {"samples", "seed", "sampling", "vary", "chunk_samples"}


def _no_unknown(t: Table, valid: set[str]) -> None:
    extra = sorted(set(t.data) - valid)
    if extra:
        raise t.fail(extra[0], f"unknown key; valid: {', '.join(sorted(valid))}")


def _whole(t: Table, key: str, default: int, lo: int, hi: int) -> int:
    if not t.has(key):
        return default
    v = t.get(key)
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise t.fail(key, f"expected a whole number from {lo} to {hi}, got {v!r}")
    return int(v)


def _numbers(t: Table, key: str, default: tuple[float, ...]) -> tuple[float, ...]:
    if not t.has(key):
        return default
    v = t.get(key)
    if not isinstance(v, list) or not v:
        raise t.fail(key, "expected a non-empty list of numbers")
    out = []
    for x in v:
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not 0 <= x <= 1e4:
            raise t.fail(key, f"expected loads from 0 to 10000 N, got {x!r}")
        out.append(float(x))
    if len(set(out)) != len(out):
        raise t.fail(key, "a load is listed twice")
    return tuple(out)


def parse_study(text: str, path: str | Path = "<study>") -> StudySpec:
    """A study from its TOML text (``path`` names it in errors and resolves relative files)."""
    import tomllib

    from .registry import KINDS

    p = Path(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DataFileError(p, f"malformed TOML: {exc}") from None
    root = Table(p, data)
    _no_unknown(root, _TOP_KEYS)
    base = p.resolve().parent
    kind = root.str("kind", list(KINDS), default="statics")
    crits = root.str_list("criteria") if root.has("criteria") else ("squared-stress",)
    for c in crits:
        if c not in CRITERIA or not CRITERIA[c].quadratic:
            quad = [n for n, v in CRITERIA.items() if v.quadratic]
            raise root.fail("criteria", f"'{c}' is not one of {', '.join(quad)}")
    if len(set(crits)) != len(crits):
        raise root.fail("criteria", "a criterion is listed twice")
    cap = root.str("capacity_set", PCSA_SETS, default=PCSA_SETS[0])
    scenarios = []
    for st in root.tables("scenarios") if root.has("scenarios") else []:
        _no_unknown(st, _SCENARIO_KEYS)
        sigma = st.number("sigma_max_N_per_cm2", positive=True) if st.has("sigma_max_N_per_cm2") else None
        scenarios.append(
            ScenarioSpec(
                label=st.str("label"),
                palsy=st.str("palsy", default="") if st.has("palsy") else "",
                without=st.str_list("without") if st.has("without") else (),
                transfers=tuple(_resolve(base, f) for f in st.str_list("transfers"))
                if st.has("transfers")
                else (),
                axes=st.str_list("axes") if st.has("axes") else (),
                capacity_set=st.str("capacity_set", PCSA_SETS, default=cap),
                sigma_max=sigma,
            )
        )
    if not scenarios:
        scenarios = [ScenarioSpec("intact", capacity_set=cap)]
    labels = [s.label for s in scenarios]
    if len(set(labels)) != len(labels):
        raise root.fail("scenarios", "two scenarios have the same label")
    mc = MonteCarlo()
    if root.has("monte_carlo"):
        mt = root.table("monte_carlo")
        _no_unknown(mt, _MC_KEYS)
        mc = MonteCarlo(
            samples=_whole(mt, "samples", 0, 0, MAX_SAMPLES),
            seed=_whole(mt, "seed", 0, 0, 2**32 - 1),
            sampling=mt.str("sampling", SAMPLERS, default="sobol"),
            vary=mt.str("vary", default="default"),
            chunk_samples=_whole(mt, "chunk_samples", 0, 0, MAX_SAMPLES),
        )
    postures: tuple[str, ...] = ()
    motion = motion_load = ""
    if root.has("motion"):
        if root.has("postures"):
            raise root.fail("motion", "give postures or motion, not both")
        motion = _resolve(base, root.str("motion"))
        motion_load = _resolve(base, root.str("motion_load"))
    elif kind == "statics":
        postures = tuple(_resolve(base, s) for s in root.str_list("postures"))
    elif root.has("postures"):
        postures = tuple(root.str_list("postures"))
    retry = root.get("retry_unconverged") if root.has("retry_unconverged") else False
    if not isinstance(retry, bool):
        raise root.fail("retry_unconverged", "expected true or false")
    options: tuple[tuple[str, object], ...] = ()
    if root.has("simulation"):
        options = tuple(sorted(_frozen(root.table("simulation").data).items()))
    spec = StudySpec(
        name=root.str("name"),
        kind=kind,
        path=str(p),
        text=text,
        postures=postures,
        motion=motion,
        motion_load=motion_load,
        loads_N=_numbers(root, "loads_N", (10.0,)),
        criteria=tuple(crits),
        scenarios=tuple(scenarios),
        monte_carlo=mc,
        model=_resolve(base, root.str("model")) if root.has("model") else "",
        tendons=_resolve(base, root.str("tendons")) if root.has("tendons") else "",
        postures_dir=_resolve(base, root.str("postures_dir")) if root.has("postures_dir") else "",
        retry_unconverged=retry,
        options=options,
    )
    KINDS[kind].check(spec, root)
    return spec


def _frozen(data: dict) -> dict:
    """TOML values made hashable (lists -> tuples)."""
    out: dict = {}
    for k, v in data.items():
        if isinstance(v, list):
            v = tuple(tuple(x) if isinstance(x, list) else x for x in v)
        elif isinstance(v, dict):
            v = tuple(sorted(_frozen(v).items()))
        out[k] = v
    return out


def load_study(path: str | Path) -> StudySpec:
    """Read a study file (errors name the file and the key)."""
    p = Path(path)
    read_toml(p)  # the file's own errors (missing, not UTF-8, malformed) first
    return parse_study(p.read_text(encoding="utf-8"), p)
