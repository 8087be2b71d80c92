"""A trusted cache of parsed data files: the TOML document of a file's bytes, kept as JSON in
fivelink's cache directory, so that a command reads each data file with the C JSON decoder
instead of the pure-Python TOML parser (measured: 8 ms of a cold ``fivelink solve key-pinch``
went to parsing its 14 files, and 3 ms to importing ``tomllib``).

Key: the SHA-256 of :data:`FORMAT` and the file's bytes. An edited file is a new entry, never
a stale one; a file's name, place and time do not matter. An entry is written only for a
document that JSON gives back unchanged (tables, arrays, strings, integers, floats, booleans);
a file with a TOML date or time is parsed every time. Read back, an entry must be a JSON
object, else it counts as none.

Trust: as every fivelink cache (:mod:`fivelink.cachedir`). The directory must be the caller's
own, writable by no one else and not replaceable through a parent others may write (checked
once per process and directory); an entry must be a regular file of the caller's that no one
else may write. Otherwise the file is parsed and nothing is written. Nothing is unpickled: an
entry is data, never code.

Writes: a temporary file (mode 600) beside the entry, renamed over it when complete (a torn
write is never under an entry's name); an unwritable or full cache only costs the parse next
time. Bounded: the directory keeps the :data:`MAX_ENTRIES` entries written last.
"""

from __future__ import annotations

import contextlib
import json
import os
import time
from pathlib import Path
from typing import Any

from ..cachedir import trusted_cache_dir, untrusted
from ..digest import sha256

#: Bumped when what an entry holds changes (older entries are then never read).
FORMAT = 1
#: Entries kept; principle, fixed before measuring: every shipped data file (about 40) and a
#: few hundred versions of a user's own files. An entry of a tendon file is about 3 kB.
MAX_ENTRIES = 512
#: A temporary file older than this [s] was left by a killed writer (a write takes < 1 s).
STALE_TMP_S = 3600.0
SUBDIR = "toml"

#: The variables :func:`~fivelink.cachedir.cache_dir` reads -> the cache's ``toml``
#: subdirectory, or None when it may not be used (checked once per process and directory).
_checked: dict[tuple[str | None, ...], Path | None] = {}
_ENV = ("FIVELINK_CACHE_DIR", "XDG_CACHE_HOME", "HOME")


def directory() -> Path | None:
    """The trusted directory of the entries (created private when missing), or None."""
    key = tuple(os.environ.get(v) for v in _ENV)
    if key[0] and not os.path.isabs(key[0]):  # a relative $FIVELINK_CACHE_DIR: from the cwd
        key += (os.getcwd(),)
    if key not in _checked:
        sub: Path | None = None
        # no usable cache (unwritable, or no home directory to put it in): parse every time
        with contextlib.suppress(OSError, RuntimeError):
            top, why = trusted_cache_dir()
            if why is None:
                sub = top / SUBDIR
                sub.mkdir(mode=0o700, exist_ok=True)
                if untrusted(sub, directory=True) is not None:
                    sub = None
        _checked[key] = sub
    return _checked[key]


def entry_key(data: bytes) -> str:
    """The entry name of a file's bytes."""
    return sha256(b"fivelink-toml-%d\0" % FORMAT + data).hexdigest()[:40]


def load(data: bytes) -> dict[str, Any] | None:
    """The cached document of a data file's bytes, or None (no entry, or none to trust)."""
    d = directory()
    if d is None:
        return None
    f = d / f"{entry_key(data)}.json"
    try:
        if untrusted(f) is not None:
            return None
        doc = json.loads(f.read_bytes())
    except (OSError, ValueError, RecursionError):
        return None
    return doc if isinstance(doc, dict) else None


def _plain(value: Any) -> bool:
    """JSON gives ``value`` back unchanged (so a TOML date or time is never stored)."""
    if isinstance(value, dict):
        return all(isinstance(k, str) and _plain(v) for k, v in value.items())
    if isinstance(value, list):
        return all(_plain(v) for v in value)
    return isinstance(value, (str, int, float))  # bool is an int


def store(data: bytes, doc: dict[str, Any]) -> None:
    """Keep ``doc``, the parsed document of ``data``, when it can be kept faithfully."""
    d = directory()
    if d is None or not _plain(doc):
        return
    import tempfile  # only a file parsed for the first time is written

    target = d / f"{entry_key(data)}.json"
    text = json.dumps(doc, separators=(",", ":")).encode()
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(dir=d, prefix=f".{target.name}.", suffix=".tmp")  # mode 600
        with os.fdopen(fd, "wb") as fh:
            fh.write(text)
        os.replace(tmp, target)
        tmp = None
        _prune(d)
    except OSError:
        pass  # an unwritable or full cache only costs the parse next time
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def _prune(d: Path) -> None:
    """Keep the ``MAX_ENTRIES`` entries written last; remove killed writers' temporaries."""
    now = time.time()
    entries = []
    for f in d.iterdir():
        with contextlib.suppress(OSError):
            mtime = f.stat().st_mtime
            if f.suffix == ".json":
                entries.append((mtime, f))
            elif f.name.endswith(".tmp") and now - mtime > STALE_TMP_S:
                f.unlink()
    entries.sort()
    for _, f in entries[: max(0, len(entries) - MAX_ENTRIES)]:
        with contextlib.suppress(OSError):
            f.unlink()
