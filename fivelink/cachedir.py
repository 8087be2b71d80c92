"""fivelink's cache directory and the rule for trusting what is in it, shared by every cache
(the compiled kernel, :mod:`fivelink.kernel.build`; the parsed data files,
:mod:`fivelink.io.tomlcache`; the soft-tissue models' numbers, :mod:`fivelink.tissue.diskcache`;
the export's strand fits). Nothing in the cache is trusted unless it is the caller's own and
writable by no one else (:func:`untrusted`), in a directory no one else may replace
(:func:`trusted_cache_dir`)."""

from __future__ import annotations

import os
import stat
from pathlib import Path


def cache_dir() -> Path:
    """``$FIVELINK_CACHE_DIR``, else ``$XDG_CACHE_HOME/fivelink``, else ``~/.cache/fivelink``."""
    if os.environ.get("FIVELINK_CACHE_DIR"):  # absolute: the compiler runs elsewhere (a
        return Path(os.environ["FIVELINK_CACHE_DIR"]).absolute()  # relative one failed in ld)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "fivelink"


def untrusted(path: Path, directory: bool = False) -> str | None:
    """Why ``path`` (a cache file, or with ``directory`` the cache directory) may not be
    trusted, or None. As ssh does with its keys: it must be the caller's own and writable by
    no one else (a file another user could write or plant is code they run as the caller);
    a file must be a regular file, not a link."""
    if not hasattr(os, "getuid"):  # pragma: no cover - no POSIX owners (Windows)
        return None
    st = path.lstat()
    uid = os.getuid()
    kind = stat.S_ISDIR(st.st_mode) if directory else stat.S_ISREG(st.st_mode)
    if not kind:
        return f"is not a {'directory' if directory else 'regular file'}"
    if st.st_uid != uid:
        return f"is owned by uid {st.st_uid}, not by you (uid {uid})"
    if st.st_mode & 0o022:
        return f"is writable by {'others' if st.st_mode & 0o002 else 'its group'} (mode {st.st_mode & 0o777:o})"
    return None


def _untrusted_ancestor(directory: Path) -> str | None:
    """An ancestor of the cache directory that others may write (so rename the cache away and
    put their own in its place): world-writable without the sticky bit."""
    for d in directory.resolve().parents:
        st = d.stat()
        if st.st_mode & 0o002 and not st.st_mode & stat.S_ISVTX:
            return f"its parent {d} is writable by others"
    return None


def trusted_cache_dir() -> tuple[Path, str | None]:
    """The cache directory (created private, mode 700, when missing) and why it may not be
    used, or None when it may."""
    directory = cache_dir()
    try:
        directory.mkdir(mode=0o700, parents=True, exist_ok=True)
        why = untrusted(directory, directory=True) or _untrusted_ancestor(directory)
    except OSError as exc:
        why = f"cannot be used ({exc.strerror or exc})"
    return directory, why
