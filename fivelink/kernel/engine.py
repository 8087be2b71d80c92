"""The kernel of one model structure: the compiled library (or the interpreted fallback) and
the calls into it. One :class:`Engine` per structure per process (:func:`engine_for`)."""

from __future__ import annotations

import ctypes
import functools
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..exceptions import InvalidValue
from ..model import ThumbModel
from ..spec import Tendon
from . import qp as npqp
from .build import load_or_build
from .config import N_ANGLES, RANGE_SLACK, info_values
from .layout import Layout, make_layout
from .posture_map import NM_PER_NMM, Geometry, PostureMap, joint_frames

_ENGINES: dict[str, Engine] = {}

_DP = ctypes.POINTER(ctypes.c_double)


def available_cores() -> int:
    """The cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def check_threads(threads, what: str = "threads") -> int:
    """A thread count: a whole number >= 1 (one error line otherwise), capped at
    :func:`available_cores` (the kernel is CPU-bound: more threads than cores only add
    overhead, and thousands would exhaust memory in OpenMP's thread start)."""
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)):
        value = None
    else:
        value = int(threads)
    if value is None or value < 1:
        raise InvalidValue(
            f"{what} must be a whole number of threads >= 1 (this process may use "
            f"{available_cores()} cores), got {threads!r}"
        )
    return min(value, available_cores())


def default_threads() -> int:
    """``$FIVELINK_THREADS`` (checked by :func:`check_threads`), else every core this process
    may use."""
    env = os.environ.get("FIVELINK_THREADS")
    if env:
        text = env.strip()
        number = int(text) if text.lstrip("+-").isdigit() else env
        return check_threads(number, "FIVELINK_THREADS")
    return available_cores()


def resolve_threads(threads) -> int:
    """``threads`` checked, or :func:`default_threads` for None."""
    return default_threads() if threads is None else check_threads(threads)


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(_DP)


@dataclass
class Engine:
    """Evaluates the posture function and solves the QP for one model structure.

    Attributes:
        layout: Offsets of parameters and outputs.
        tendons: The tendons the structure was made from (patterns, node order).
        lib: The compiled library, or None (interpreted fallback).
    """

    layout: Layout
    tendons: tuple[Tendon, ...]
    lib: ctypes.CDLL | None
    _function: object = field(default=None, repr=False)
    _info: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.intc), repr=False)

    def __post_init__(self) -> None:
        self._info = np.array(info_values(self.layout), dtype=np.intc)

    @property
    def compiled(self) -> bool:
        return self.lib is not None

    def function(self):
        """The CasADi function (built on first use; not needed when compiled)."""
        if self._function is None:
            from .symbolic import build_function

            self._function = build_function(self.layout, self.tendons)
        return self._function

    # ---------------------------------------------------------------- evaluation

    def evaluate_raw(
        self, q: np.ndarray, p: np.ndarray | Geometry, threads: int | None = None
    ) -> np.ndarray:
        """The flat outputs (N, n_out) of N postures q (N, 5) [rad] with geometry p (P,) or
        (N, P) (:meth:`evaluate_batch` names them)."""
        q = np.ascontiguousarray(np.atleast_2d(q), dtype=float)
        p = np.ascontiguousarray(getattr(p, "vector", p), dtype=float)
        n = q.shape[0]
        out = np.empty((n, self.layout.n_out))
        if self.lib is None:
            pp = np.broadcast_to(np.atleast_2d(p), (n, p.shape[-1]))
            f = self.function()
            fm = f.map(n, "thread", default_threads()) if n > 1 else f
            out[:] = np.asarray(fm(q.T, pp.T)).T.reshape(n, -1)
            return out
        self.lib.fl_eval_batch(
            ctypes.c_int(n),
            ctypes.c_int(resolve_threads(threads)),
            self._info.ctypes.data_as(ctypes.POINTER(ctypes.c_int)),
            _ptr(q),
            ctypes.c_long(N_ANGLES),
            _ptr(p),
            ctypes.c_long(p.shape[-1] if p.ndim == 2 else 0),
            _ptr(out),
        )
        return out

    def evaluate_batch(
        self, q: np.ndarray, p: np.ndarray | Geometry, threads: int | None = None
    ) -> PostureMap:
        """The outputs of N postures q (N, 5) [rad] with geometry p (P,) or (N, P)."""
        return PostureMap(self.layout, self.evaluate_raw(q, p, threads))

    def evaluate(self, q: np.ndarray, p: np.ndarray | Geometry) -> PostureMap:
        """The outputs of one posture q (5,) [rad]."""
        return PostureMap(
            self.layout, self.evaluate_raw(np.asarray(q, dtype=float)[None], p, threads=1)[0]
        )

    def geometry(self, p: np.ndarray) -> Geometry:
        """A geometry vector (P,) or (N, P) [m] with named views."""
        return Geometry(self.layout, p)

    # ---------------------------------------------------------------- QP

    def qp(self, R: np.ndarray, d: np.ndarray, h: np.ndarray, ub: np.ndarray):  # noqa: N803
        """One QP in the scaled units: (status, x [N], lambda, iterations, residual [N·mm])."""
        if self.lib is None:
            return npqp.solve_qp(R, d, h, ub)
        return solve_qp_c(self.lib, R, d, h, ub)

    def _buffers(self, n: int) -> dict[str, np.ndarray]:
        """The output arrays of ``fl_solve_batch`` for n samples."""
        m, n_dof = self.layout.m, self.layout.n_dof
        return {
            "forces": np.zeros((n, m)),
            "status": np.zeros(n, dtype=np.intc),
            "residual": np.full(n, np.nan),
            "rforce": np.full((n, 3, 3), np.nan),
            "rmoment": np.full((n, 3, 3), np.nan),
            "lam": np.zeros((n, n_dof)),
            "iters": np.zeros(n, dtype=np.intc),
            "frames": np.full((n, 27), np.nan),
        }

    def _solve_args(self, n, threads, q, qlo, qhi, check_range, inputs, strides, out) -> tuple:
        """The ctypes arguments of ``fl_solve_batch``; ``inputs`` are p, load, h, ub (C
        contiguous), ``strides`` their row lengths (0 = one row for all samples)."""
        ip = ctypes.POINTER(ctypes.c_int)
        per_sample = []
        for a, stride in zip(inputs, strides, strict=True):
            per_sample += [_ptr(a), ctypes.c_long(stride)]
        return (
            ctypes.c_int(n),
            ctypes.c_int(threads),
            self._info.ctypes.data_as(ip),
            _ptr(q),
            ctypes.c_long(N_ANGLES),
            _ptr(qlo),
            _ptr(qhi),
            ctypes.c_int(int(check_range)),
            *per_sample,
            _ptr(out["forces"]),
            out["status"].ctypes.data_as(ip),
            _ptr(out["residual"]),
            _ptr(out["rforce"]),
            _ptr(out["rmoment"]),
            _ptr(out["lam"]),
            out["iters"].ctypes.data_as(ip),
            _ptr(out["frames"]),
            *(_ptr(out[k]) if k in out else None for k in ("outputs", "mu", "nu", "hinge")),
        )

    def solve_batch(self, q, qlo, qhi, check_range, p, load, h, ub, threads=None):
        """Raw batch solve; see ``fl_solve_batch``. Arrays broadcast along the first axis."""
        q = np.ascontiguousarray(np.atleast_2d(q), dtype=float)
        n = q.shape[0]
        load = np.broadcast_to(np.asarray(load, dtype=float).reshape(-1), (n,))
        args = [np.ascontiguousarray(a, dtype=float) for a in (p, load, h, ub)]
        # per-sample rows (stride = row length) or one row for all (stride 0); the load is (N,)
        strides = [args[0].shape[-1] if args[0].ndim == 2 else 0, 1]
        strides += [a.shape[-1] if a.ndim == 2 else 0 for a in args[2:]]
        out = self._buffers(n)
        if self.lib is None:
            return self._named_frames(
                self._solve_batch_python(q, qlo, qhi, check_range, args, strides, out)
            )
        limits = [np.ascontiguousarray(x, dtype=float) for x in (qlo, qhi)]
        self.lib.fl_solve_batch(
            *self._solve_args(
                n, resolve_threads(threads), q, *limits, check_range, args, strides, out
            )
        )
        return self._named_frames(out)

    def _named_frames(self, out: dict) -> dict:
        """``frames`` as the posture map names them: (N, 3 surfaces, 3, 3), columns x y z."""
        out["frames"] = joint_frames(out["frames"])
        return out

    def single_call(self, skeleton, check_range, p, h, ub, *, record: bool = False):
        """A zero-argument C call solving one posture into preallocated buffers: (call,
        buffers); write ``buffers["q"]`` and ``buffers["load"]`` first. With ``record``, the
        float outputs are views into one array ``buffers["record"]`` (one copy keeps them
        all) and include ``outputs`` (n_out,), the posture function's whole output (what
        :meth:`evaluate` gives) from the same evaluation, and the rest of the solution's
        record: the bound multipliers ``mu``, ``nu`` (m,) and the reactions' moments about
        their hinges ``hinge`` (n_dof,) [N·m] (``solution_record`` in ``fl_kernel.c``)."""
        assert self.lib is not None
        buf = {
            "q": np.zeros(N_ANGLES),
            "load": np.zeros(1),
            **self._buffers(1),
            "qlo": np.ascontiguousarray(skeleton.lower, dtype=float),
            "qhi": np.ascontiguousarray(skeleton.upper, dtype=float),
            "p": np.ascontiguousarray(p, dtype=float),
            "h": np.ascontiguousarray(h, dtype=float),
            "ub": np.ascontiguousarray(ub, dtype=float),
        }
        if record:
            block = np.zeros(self.record_size)
            buf.update(self.record_views(block), record=block)
        inputs = [buf["p"], buf["load"], buf["h"], buf["ub"]]
        args = self._solve_args(
            1, 1, buf["q"], buf["qlo"], buf["qhi"], check_range, inputs, [0, 0, 0, 0], buf
        )
        fn = self.lib.fl_solve_batch

        def call() -> None:
            fn(*args)

        return call, buf

    @functools.cached_property
    def _record_slices(self) -> tuple[tuple[str, int, int, tuple[int, ...]], ...]:
        m, n = self.layout.m, self.layout.n_dof
        shapes = {
            "outputs": (self.layout.n_out,),
            "forces": (m,),
            "lam": (n,),
            "residual": (1,),
            "rforce": (3, 3),
            "rmoment": (3, 3),
            "frames": (27,),
            "mu": (m,),
            "nu": (m,),
            "hinge": (n,),
        }
        out, at = [], 0
        for name, shape in shapes.items():
            size = math.prod(shape)
            out.append((name, at, at + size, shape))
            at += size
        return tuple(out)

    @property
    def record_size(self) -> int:
        """Length of a single call's record array (:meth:`single_call`)."""
        return self._record_slices[-1][2]

    def record_views(self, record: np.ndarray, names=None) -> dict[str, np.ndarray]:
        """The named views of a single call's record array (or of a copy of it); ``names``:
        only these."""
        return {
            name: record[start:stop] if shape is None else record[start:stop].reshape(shape)
            for name, start, stop, shape in self._record_parts(names)
        }

    def _record_parts(self, names: frozenset | None) -> tuple:
        """(name, start, stop, shape or None for 1-D) of the record's parts in ``names``."""
        parts = self._parts_of.get(names)
        if parts is None:
            parts = self._parts_of[names] = tuple(
                (name, start, stop, shape if len(shape) > 1 else None)
                for name, start, stop, shape in self._record_slices
                if names is None or name in names
            )
        return parts

    @functools.cached_property
    def _parts_of(self) -> dict:
        return {}

    def _solve_batch_python(self, q, qlo, qhi, check_range, args, strides, out):
        """The same as ``fl_solve_batch``, one sample at a time (no compiler)."""
        p, load, h, ub = args

        def row(a, stride, k):
            return a[k] if stride else a

        outs = self.evaluate_batch(q, p)
        for k in range(q.shape[0]):
            qk, lk = q[k], float(load[k])
            if not np.all(np.isfinite(qk)) or not np.isfinite(lk) or lk < 0:
                out["status"][k] = npqp.NOT_FINITE
                continue
            if check_range and np.any((qk < qlo - RANGE_SLACK) | (qk > qhi + RANGE_SLACK)):
                out["status"][k] = npqp.OUT_OF_RANGE
                continue
            o = outs[k]
            out["frames"][k] = o.raw_frames
            if not o.valid():
                out["status"][k] = npqp.BAD_GEOMETRY
                continue
            eq = o.equilibrium(lk)
            st, x, lam, it, res = npqp.solve_qp(
                eq.R, eq.d, row(h, strides[2], k), row(ub, strides[3], k)
            )
            out["status"][k], out["iters"][k], out["residual"][k] = st, it, res
            out["lam"][k] = lam
            if st == npqp.SOLVED:
                out["forces"][k] = x
                out["rforce"][k], mo = o.reaction_maps.apply(x, lk)
                out["rmoment"][k] = mo / NM_PER_NMM
        return out


def solve_qp_c(lib: ctypes.CDLL, R, d, h, ub):  # noqa: N803
    """``fl_qp`` through ctypes."""
    R = np.ascontiguousarray(R, dtype=float)  # noqa: N806
    n, m = R.shape
    d, h, ub = (np.ascontiguousarray(a, dtype=float) for a in (d, h, ub))
    x, lam = np.zeros(m), np.zeros(n)
    it, res = ctypes.c_int(0), ctypes.c_double(0.0)
    st = lib.fl_qp(
        ctypes.c_int(n),
        ctypes.c_int(m),
        _ptr(R),
        _ptr(d),
        _ptr(h),
        _ptr(ub),
        _ptr(x),
        _ptr(lam),
        ctypes.byref(it),
        ctypes.byref(res),
    )
    return int(st), x, lam, int(it.value), float(res.value)


def engine_for(thumb: ThumbModel, tendons: Sequence[Tendon]) -> Engine:
    """The engine of a model's structure (built or loaded once per process)."""
    layout = make_layout(thumb, tendons)
    key = layout.key(tendons)
    if key not in _ENGINES:
        holder: dict = {}

        def make():
            from .symbolic import build_function

            holder["f"] = build_function(layout, tendons)
            return holder["f"]

        lib = load_or_build(key, make)
        if lib is not None:
            for name in ("fl_qp", "fl_eval_batch", "fl_solve_batch"):
                getattr(lib, name).restype = ctypes.c_int
        _ENGINES[key] = Engine(layout, tuple(tendons), lib, holder.get("f"))
    return _ENGINES[key]
