"""SHA-256 for the caches' keys and the compiled kernel's check, without OpenSSL.

``hashlib`` loads OpenSSL's libcrypto when it is imported (measured: 2.5 ms of a 0.2 s cold
``fivelink solve``, more than all its hashing of a few kB). CPython's own SHA-256, the module
``hashlib`` itself falls back to, gives the same digests; where it is missing, ``hashlib``'s
is used."""

from __future__ import annotations

try:  # CPython >= 3.12
    from _sha2 import sha256  # type: ignore[import-not-found]
except ImportError:  # pragma: no cover - the interpreter's version decides
    try:  # CPython 3.11
        from _sha256 import sha256  # type: ignore[import-not-found,no-redef]
    except ImportError:
        from hashlib import sha256  # type: ignore[assignment,no-redef]

__all__ = ["sha256"]
