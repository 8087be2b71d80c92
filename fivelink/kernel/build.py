"""Compile the kernel to C with the system compiler and cache it on disk.

The cache key is the hash of everything the shared library depends on: the model structure
(:meth:`Layout.key`), the C source of the QP kernel, the compiler and its flags. A cache hit
loads the library without building the CasADi graph (so a warm start imports no more than
numpy, Pinocchio and CasADi). Each library is stored with the SHA-256 of its bytes; a file
that does not match (truncated, corrupted) is rebuilt, never loaded; nor is a library or a
cache directory that is not the caller's own or that others may write (:func:`untrusted`). With no C compiler (or
``FIVELINK_NO_COMPILE=1``) the interpreted CasADi function and the NumPy QP kernel give the
same numbers, more slowly; that is said once on stderr.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import sys
import time
from pathlib import Path

# the cache directory and its trust rule live in fivelink.cachedir (every cache shares them);
# re-exported here, where the kernel's callers and tests have always found them
from ..cachedir import cache_dir as cache_dir
from ..cachedir import trusted_cache_dir as trusted_cache_dir
from ..cachedir import untrusted as untrusted
from ..digest import sha256
from ..exceptions import FivelinkError
from .config import config_header

KERNEL_C = Path(__file__).resolve().parent / "fl_kernel.c"
CFLAGS = ("-O2", "-fPIC", "-shared", "-fopenmp", "-std=c99", "-ffp-contract=off")
_warned = False
#: Below this free space [bytes] a failed compile is reported as a full disk.
MIN_FREE_BYTES = 20_000_000
#: Waits [s] between attempts to load a library just built (a racing build's rename).
RACE_WAITS_S = (0.05, 0.2, 0.5)


def compiler() -> str | None:
    """The C compiler to use (``$CC``, gcc or cc), or None (no compiler, or
    ``FIVELINK_NO_COMPILE=1``)."""
    if os.environ.get("FIVELINK_NO_COMPILE") == "1":
        return None
    for cc in (os.environ.get("CC"), "gcc", "cc"):
        if cc and shutil.which(cc):
            return cc
    return None


#: The Python the generated posture function is written from (the symbolic kernel, its
#: layout and every block kind's length): a change to any of them is a new library.
GENERATOR_SOURCES = (
    Path(__file__).resolve().parent / "symbolic.py",
    Path(__file__).resolve().parent / "layout.py",
    Path(__file__).resolve().parent.parent / "blocks",
)


def _generator_text() -> str:
    files = []
    for source in GENERATOR_SOURCES:
        files += sorted(source.glob("*.py")) if source.is_dir() else [source]
    return "\n".join(f"{f.name}\n{f.read_text()}" for f in files)


def _outside_kinds_text() -> str:
    """The code of every block kind registered from outside the package: the file of its
    length function (its bytecode where it has none), so that a changed outside kind is a new
    library too, not only a changed letter. Nothing for the package's own kinds."""
    import inspect

    from ..blocks import BLOCK_KINDS

    parts = []
    for letter, kind in BLOCK_KINDS.items():
        fn = kind.length
        if getattr(fn, "__module__", "").startswith("fivelink.blocks."):
            continue  # the package's own: in _generator_text
        try:
            found = inspect.getsourcefile(fn)
        except TypeError:  # a built-in or C function
            found = None
        path = Path(found) if found else None
        if path is not None and path.is_file():
            text = path.read_text()
        else:
            code = getattr(fn, "__code__", None)
            text = repr((code.co_code, code.co_consts, code.co_names)) if code else repr(fn)
        parts.append(f"{letter}\n{text}")
    return "\n".join(parts)


def library_key(structure_key: str, cc: str) -> str:
    """Hash of the structure, the kernel source, its generated ``fl_config.h``, the Python it
    is generated from (:data:`GENERATOR_SOURCES`, and the code of block kinds registered from
    outside the package), the compiler and the flags."""
    text = "\n".join(
        [
            structure_key,
            KERNEL_C.read_text(),
            config_header(),
            _generator_text(),
            _outside_kinds_text(),
            cc,
            " ".join(CFLAGS),
        ]
    )
    return sha256(text.encode()).hexdigest()[:24]


def _sha(path: Path) -> str:
    return sha256(path.read_bytes()).hexdigest()


def _load_verified(lib: Path, symbols: tuple[str, ...]) -> ctypes.CDLL | None:
    """The cached library if it and its hash are the caller's own, writable by no one else,
    its bytes match the recorded hash and it has every one of ``symbols``."""
    sidecar = lib.with_suffix(".sha256")
    if not (lib.is_file() and sidecar.is_file()):
        return None
    for f in (lib, sidecar):
        why = untrusted(f)
        if why is not None:
            _warn(f"{f} {why}: not loaded (rebuilt)")
            return None
    if sidecar.read_text().strip() != _sha(lib):
        return None
    try:
        loaded = ctypes.CDLL(str(lib))
    except OSError:
        return None
    if not all(hasattr(loaded, name) for name in symbols):
        return None
    return loaded


def _warn(message: str) -> None:
    """One line on stderr, once per process."""
    global _warned
    if not _warned:
        sys.stderr.write(f"fivelink: {message}\n")
        _warned = True


def _file_size_limit() -> int | None:
    """This process's largest file [bytes] (``ulimit -f``), or None when unlimited."""
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    except (ImportError, OSError, ValueError):  # pragma: no cover - no POSIX limits
        return None
    return None if soft == resource.RLIM_INFINITY else int(soft)


def _compile(function, lib: Path, cc: str) -> None:
    """Generate C for ``function`` (a CasADi Function; None: the QP-only library) and build
    ``lib`` atomically."""
    import subprocess  # only a cache miss compiles: a warm start does not import these
    import tempfile

    lib.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
        (Path(tmp) / "fl_config.h").write_text(config_header())
        sources = ["-I.", str(KERNEL_C)]
        if function is None:
            sources.insert(0, "-DFL_QP_ONLY")
        else:
            import casadi as ca

            gen = ca.CodeGenerator(
                "posture_map.c", {"casadi_real": "double", "casadi_int": "long long int"}
            )
            gen.add(function)
            gen.generate(tmp + os.sep)
            # relative: the library does not embed the temporary directory's name, so builds
            # by racing processes are the same bytes
            sources.insert(0, "posture_map.c")
        out = Path(tmp) / lib.name
        for flags in (CFLAGS, tuple(f for f in CFLAGS if f != "-fopenmp")):  # no OpenMP: serial
            cmd = [cc, *flags, *sources, "-o", str(out), "-lm"]
            proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp)
            if proc.returncode == 0:
                break
        else:
            limit = _file_size_limit()
            if limit is not None and any(f.stat().st_size >= limit for f in Path(tmp).iterdir()):
                raise FivelinkError(  # a source cut short reads as a syntax error too
                    f"compiling the kernel failed: the file size limit (ulimit -f: {limit} "
                    "bytes) cut its C source or library short"
                )
            free = shutil.disk_usage(tmp).free
            if free < MIN_FREE_BYTES:  # a truncated source reads as a syntax error
                raise FivelinkError(
                    f"compiling the kernel failed: no space left in {lib.parent} "
                    f"({free / 1e6:.1f} MB free)"
                )
            raise FivelinkError(
                f"compiling the kernel failed ({' '.join(cmd)}): {proc.stderr.strip()[:400]}"
            )
        os.chmod(out, 0o755)  # the caller's own, writable by no one else (untrusted())
        digest = _sha(out)
        sidecar = Path(tmp) / "hash"
        sidecar.write_text(digest + "\n")
        os.chmod(sidecar, 0o644)
        os.replace(out, lib)
        os.replace(sidecar, lib.with_suffix(".sha256"))


_QP_LIB: list = []


def qp_library() -> ctypes.CDLL | None:
    """The QP-only library (``fl_qp``) for the exact backend, or None without a compiler."""
    if not _QP_LIB:
        lib = load_or_build("qp-only", lambda: None, symbols=("fl_qp",))
        if lib is not None:
            lib.fl_qp.restype = ctypes.c_int
        _QP_LIB.append(lib)
    return _QP_LIB[0]


#: What a structure's library exports (engine.py calls them).
KERNEL_SYMBOLS = ("fl_qp", "fl_eval_batch", "fl_solve_batch")


def load_or_build(
    structure_key: str, make_function, symbols: tuple[str, ...] = KERNEL_SYMBOLS
) -> ctypes.CDLL | None:
    """The compiled kernel library for a structure (``make_function()`` builds its CasADi
    function on a cache miss), or None when no compiler is available or the cache directory
    may not be trusted (:func:`untrusted`: then nothing is loaded from it and the interpreted
    kernel runs, said once on stderr)."""
    cc = compiler()
    if cc is None:
        _warn(
            "no C compiler found (or FIVELINK_NO_COMPILE=1): using the interpreted "
            "kernel (same numbers, slower)"
        )
        return None
    directory, why = trusted_cache_dir()
    if why is not None:
        _warn(
            f"cache directory {directory} {why}: nothing is loaded from it (make it yours "
            "with chmod go-w, or set FIVELINK_CACHE_DIR); using the interpreted kernel "
            "(same numbers, slower)"
        )
        return None
    lib = directory / f"fl_{library_key(structure_key, cc)}.so"
    loaded = _load_verified(lib, symbols)
    if loaded is not None:
        return loaded
    try:
        _compile(make_function(), lib, cc)
        for wait_s in RACE_WAITS_S:  # another process may be between its two renames
            loaded = _load_verified(lib, symbols)
            if loaded is not None:
                break
            time.sleep(wait_s)
        else:
            raise FivelinkError(f"the compiled kernel {lib} cannot be loaded")
    except (FivelinkError, OSError) as exc:
        _warn(f"{exc}; using the interpreted kernel (same numbers, slower)")
        return None
    return loaded
