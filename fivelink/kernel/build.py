"""Compile the kernel to C with the system compiler and cache it on disk.

The cache key is the hash of everything the shared library depends on: the model structure
(:meth:`Layout.key`), the C source of the QP kernel, the compiler and its flags. A cache hit
loads the library without building the CasADi graph (so a warm start imports no more than
numpy, Pinocchio and CasADi). Each library is stored with the SHA-256 of its bytes; a file
that does not match (truncated, corrupted) is rebuilt, never loaded. With no C compiler (or
``FIVELINK_NO_COMPILE=1``) the interpreted CasADi function and the NumPy QP kernel give the
same numbers, more slowly; that is said once on stderr.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from ..exceptions import FivelinkError

KERNEL_C = Path(__file__).resolve().parent / "fl_kernel.c"
CFLAGS = ("-O2", "-fPIC", "-shared", "-fopenmp", "-std=c99", "-ffp-contract=off")
_warned = False


def cache_dir() -> Path:
    """``$FIVELINK_CACHE_DIR``, else ``$XDG_CACHE_HOME/fivelink``, else ``~/.cache/fivelink``."""
    if os.environ.get("FIVELINK_CACHE_DIR"):
        return Path(os.environ["FIVELINK_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "fivelink"


def compiler() -> str | None:
    """The C compiler to use (``$CC``, gcc or cc), or None (no compiler, or
    ``FIVELINK_NO_COMPILE=1``)."""
    if os.environ.get("FIVELINK_NO_COMPILE") == "1":
        return None
    for cc in (os.environ.get("CC"), "gcc", "cc"):
        if cc and shutil.which(cc):
            return cc
    return None


def library_key(structure_key: str, cc: str) -> str:
    """Hash of the structure, the kernel source, the compiler and the flags."""
    text = "\n".join([structure_key, KERNEL_C.read_text(), cc, " ".join(CFLAGS)])
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _load_verified(lib: Path) -> ctypes.CDLL | None:
    """The cached library if it exists and its bytes match its recorded hash."""
    sidecar = lib.with_suffix(".sha256")
    if not (lib.is_file() and sidecar.is_file()):
        return None
    if sidecar.read_text().strip() != _sha(lib):
        return None
    try:
        return ctypes.CDLL(str(lib))
    except OSError:
        return None


def _compile(function, lib: Path, cc: str) -> None:
    """Generate C for ``function`` (a CasADi Function; None: the QP-only library) and build
    ``lib`` atomically."""
    lib.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
        sources = [str(KERNEL_C)]
        if function is None:
            sources.insert(0, "-DFL_QP_ONLY")
        else:
            import casadi as ca

            gen = ca.CodeGenerator(
                "posture_map.c", {"casadi_real": "double", "casadi_int": "long long int"}
            )
            gen.add(function)
            gen.generate(tmp + os.sep)
            sources.insert(0, str(Path(tmp) / "posture_map.c"))
        out = Path(tmp) / lib.name
        for flags in (CFLAGS, tuple(f for f in CFLAGS if f != "-fopenmp")):  # no OpenMP: serial
            cmd = [cc, *flags, *sources, "-o", str(out), "-lm"]
            proc = subprocess.run(cmd, capture_output=True, text=True)
            if proc.returncode == 0:
                break
        else:
            raise FivelinkError(
                f"compiling the kernel failed ({' '.join(cmd)}): {proc.stderr.strip()[:400]}"
            )
        digest = _sha(out)
        os.replace(out, lib)
        lib.with_suffix(".sha256").write_text(digest + "\n")


_QP_LIB: list = []


def qp_library() -> ctypes.CDLL | None:
    """The QP-only library (``fl_qp``) for the exact backend, or None without a compiler."""
    if not _QP_LIB:
        lib = load_or_build("qp-only", lambda: None)
        if lib is not None:
            lib.fl_qp.restype = ctypes.c_int
        _QP_LIB.append(lib)
    return _QP_LIB[0]


def load_or_build(structure_key: str, make_function) -> ctypes.CDLL | None:
    """The compiled kernel library for a structure (``make_function()`` builds its CasADi
    function on a cache miss), or None when no compiler is available."""
    global _warned
    cc = compiler()
    if cc is None:
        if not _warned:
            sys.stderr.write(
                "fivelink: no C compiler found (or FIVELINK_NO_COMPILE=1): using the interpreted "
                "kernel (same numbers, slower)\n"
            )
            _warned = True
        return None
    lib = cache_dir() / f"fl_{library_key(structure_key, cc)}.so"
    loaded = _load_verified(lib)
    if loaded is not None:
        return loaded
    try:
        _compile(make_function(), lib, cc)
        loaded = _load_verified(lib)
        if loaded is None:
            raise FivelinkError(f"the compiled kernel {lib} cannot be loaded")
    except (FivelinkError, OSError) as exc:
        if not _warned:
            sys.stderr.write(
                f"fivelink: {exc}; using the interpreted kernel (same numbers, slower)\n"
            )
            _warned = True
        return None
    return loaded
