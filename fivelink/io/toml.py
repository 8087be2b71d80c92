"""The one table reader every data file goes through: typed access to TOML tables whose
errors name the file and the key, and the lookup of shipped data files by name."""

from __future__ import annotations

import builtins
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import DataFileError, UnknownName
from ..resources import data_dir
from . import tomlcache

UNIT_TOL = 1e-4  #: a direction whose norm differs from 1 by more than this is an error
#: Largest distance of any point from the trapezium origin [mm]: the forearm origins of the
#: extrinsic muscles lie within about 250 mm (an adult forearm is 250-290 mm long).
MAX_POINT_MM = 400.0


def read_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file, reporting a missing, unreadable or malformed file as
    :class:`DataFileError`. A file parsed before is read from the trusted cache of parsed
    documents (:mod:`fivelink.io.tomlcache`, keyed by the file's bytes)."""
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except FileNotFoundError:
        raise DataFileError(path, "file not found") from None
    except IsADirectoryError:
        raise DataFileError(path, "is a directory, expected a .toml file") from None
    except PermissionError:
        raise DataFileError(path, "cannot be read (permission denied)") from None
    doc = tomlcache.load(data)
    if doc is None:
        doc = _parse(path, data)
        tomlcache.store(data, doc)
    return doc


def _parse(path: Path, data: bytes) -> dict[str, Any]:
    """The TOML document of a file's bytes (what ``tomllib.load`` gives)."""
    import tomllib  # only for a file not in the cache

    try:
        return tomllib.loads(data.decode())
    except UnicodeDecodeError as exc:
        raise DataFileError(path, f"is not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise DataFileError(path, f"malformed TOML: {exc}") from None


class Table:
    """Typed, validated access to one TOML table, errors naming file and key."""

    def __init__(self, path: Path, data: dict[str, Any], prefix: builtins.str = "") -> None:
        self.path, self.data, self.prefix = path, data, prefix

    def _key(self, key: builtins.str) -> builtins.str:
        return f"{self.prefix}{key}"

    def fail(self, key: builtins.str, msg: builtins.str) -> DataFileError:
        return DataFileError(self.path, f"key '{self._key(key)}': {msg}")

    def name_of_file(self) -> builtins.str:
        """The ``name`` key, which must equal the file's stem: names stay unique per directory,
        and a copied file that keeps its name is caught."""
        name = self.str("name")
        stem = Path(self.path).stem
        if name != stem:
            raise self.fail(
                "name", f"'{name}' differs from the file name '{stem}'; rename one so they match"
            )
        return name

    def has(self, key: builtins.str) -> bool:
        return key in self.data

    def get(self, key: builtins.str) -> Any:
        if key not in self.data:
            raise DataFileError(self.path, f"missing key '{self._key(key)}'")
        return self.data[key]

    def table(self, key: builtins.str) -> Table:
        value = self.get(key)
        if not isinstance(value, dict):
            raise self.fail(key, "expected a table")
        return Table(self.path, value, f"{self._key(key)}.")

    def tables(self, key: builtins.str) -> list[Table]:
        value = self.get(key)
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.fail(key, "expected an array of tables ([[...]])")
        return [Table(self.path, v, f"{self._key(key)}[{i}].") for i, v in enumerate(value)]

    def str(
        self,
        key: builtins.str,
        choices: Iterable[builtins.str] | None = None,
        default: builtins.str | None = None,
    ) -> builtins.str:
        if default is not None and key not in self.data:
            return default
        value = self.get(key)
        if not isinstance(value, str) or not value.strip():
            raise self.fail(key, "expected a non-empty string")
        if choices is not None and value not in choices:
            raise self.fail(key, f"'{value}' is not one of {', '.join(choices)}")
        return value

    def str_list(self, key: builtins.str) -> tuple[builtins.str, ...]:
        value = self.get(key)
        if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
            raise self.fail(key, "expected a non-empty list of strings")
        return tuple(value)

    def number(self, key: builtins.str, positive: bool = False) -> float:
        value = self.get(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"expected a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise self.fail(key, f"expected a finite number, got {value}")
        if positive and value <= 0.0:
            raise self.fail(key, f"must be > 0, got {value:g}")
        return value

    def point_mm(self, key: builtins.str) -> np.ndarray:
        """A 3-vector [mm] within ``MAX_POINT_MM`` of the trapezium origin."""
        vec = self.vector(key)
        with np.errstate(over="ignore"):  # 1e308: inf, refused below
            dist = float(np.linalg.norm(vec))
        if dist > MAX_POINT_MM:
            raise self.fail(
                key,
                f"the point is {dist:.0f} mm from the trapezium origin; anatomical points lie "
                f"within {MAX_POINT_MM:g} mm (the forearm is 250-290 mm long)",
            )
        return vec

    def vector(self, key: builtins.str, n: int = 3, unit: bool = False) -> np.ndarray:
        value = self.get(key)
        if (
            not isinstance(value, list)
            or len(value) != n
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        ):
            raise self.fail(key, f"expected a list of {n} numbers, got {value!r}")
        vec = np.array(value, dtype=float)
        if not np.all(np.isfinite(vec)):
            raise self.fail(key, f"expected finite numbers, got {value!r}")
        if unit:
            with np.errstate(over="ignore"):
                norm = float(np.linalg.norm(vec))
            if abs(norm - 1.0) > UNIT_TOL:
                raise self.fail(key, f"direction must be a unit vector, its norm is {norm:.6g}")
            vec = vec / norm
        return vec


_ANY = object()


def check_keys(data: Mapping[str, Any], spec: Mapping[str, Any], path: Path, prefix: str = "") -> None:
    """A :class:`DataFileError` naming the first key of ``data`` that ``spec`` does not list
    (the nearest valid one suggested), at any depth: a misspelt key is an error, never a
    default used silently. ``spec`` maps each key to the spec of its table (or of each table
    of an array of tables), or to None for a value; the key ``"*"`` stands for any name."""
    for key, value in data.items():
        sub = spec.get(key, spec.get("*", _ANY))
        if sub is _ANY:
            import difflib  # only for the error's suggestion

            valid = sorted(k for k in spec if k != "*")
            near = difflib.get_close_matches(key, valid, n=1)
            hint = f" (did you mean '{near[0]}'?)" if near else ""
            where = f"in [{prefix[:-1]}]" if prefix else "at the top level"
            raise DataFileError(
                path,
                f"unknown key '{prefix}{key}' {where}{hint}; valid: {', '.join(valid)}",
            )
        if isinstance(sub, Mapping):
            if isinstance(value, dict):
                check_keys(value, sub, path, f"{prefix}{key}.")
            elif isinstance(value, list) and all(isinstance(v, dict) for v in value):
                for i, v in enumerate(value):
                    check_keys(v, sub, path, f"{prefix}{key}[{i}].")


def resolve(kind: str, name_or_path: str | Path, directory: str | Path | None = None) -> Path:
    """Path of a data file given its name (looked up in ``directory`` or the shipped one) or
    its path."""
    candidate = Path(name_or_path)
    try:
        is_file, is_dir = candidate.is_file(), candidate.is_dir()
    except OSError:  # e.g. a name too long for the file system: not a path, a bad name
        raise UnknownName(
            kind.rstrip("s"), str(name_or_path)[:80], available(kind, directory)
        ) from None
    if candidate.suffix == ".toml" and is_file:
        return candidate
    if is_dir:  # a directory holding exactly one file of this kind
        files = sorted(candidate.glob("*.toml"))
        if len(files) == 1:
            return files[0]
        raise DataFileError(
            candidate,
            f"expected one {kind} file (*.toml) in the directory, found {len(files)}: {', '.join(f.name for f in files) or 'none'}",
        )
    base = Path(directory) if directory is not None else data_dir(kind)
    path = base / f"{name_or_path}.toml"
    try:
        found = path.is_file()
    except OSError:
        found = False
    if not found:
        raise UnknownName(kind.rstrip("s"), str(name_or_path)[:80], available(kind, directory))
    return path


def available(kind: str, directory: str | Path | None = None) -> list[str]:
    """Names of the data files of a kind in ``directory`` (default: the shipped one)."""
    base = Path(directory) if directory is not None else data_dir(kind)
    if not base.is_dir():
        raise DataFileError(base, f"{kind} directory not found")
    return sorted(p.stem for p in base.glob("*.toml"))
