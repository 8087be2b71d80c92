r"""The free rigid body of both soft-tissue models, its integrators and its simulation record.

Both models move one rigid bone among fixed ones (the CMC1 model's first metacarpal, the carpus
model's scaphoid); each supplies only the net wrench on it. This module holds the rest:

* :class:`FreeBody`: mass [kg], inertia [kg m^2] (principal moments (3,) or a body-frame
  matrix (3, 3)) and an optional viscous drag; the Newton-Euler state derivative of
  ``y = (position [m], unit quaternion (w, x, y, z), velocity [m/s], body angular velocity
  [rad/s])``: :math:`\dot v = (F - b v)/m`, :math:`I \dot\omega = R^T M - (b/m) I\omega -
  \omega \times I\omega`, :math:`\dot q = \tfrac12 q \otimes \omega`.
* :func:`integrate`: SciPy's error-controlled ``solve_ivp`` (any of its methods) over a state
  ``y``, sampled at output times, with a progress bar, pieces between which a model updates
  itself (``after_piece``) and a stop event checked at each output time (``stop``).
* :func:`drift`: the quasi-static explicit Euler scheme (inertia dropped: the body moves at
  the drag's terminal velocity under the net wrench).
* :func:`relax`: a damped settling to a static equilibrium (dynamic relaxation).
* :class:`Simulation`: times, poses and cost of a run, ``to_dict`` and tail statistics; each
  model's record extends it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ..exceptions import FivelinkError, InvalidValue, UnknownName
from ..units import MM
from .body import cross, matrix_to_quat, quat_rate, quat_to_matrix, rotvec_to_matrix

#: A model's net wrench on the body at a time [s] and pose (rotation, position [m]) in the
#: fixed frame: force [N] and moment [N m] about the body's centre of mass.
WrenchFn = Callable[[float, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
#: A pose callback: (time [s], rotation, position [m]).
PoseFn = Callable[[float, np.ndarray, np.ndarray], object]


@dataclass(frozen=True, eq=False)
class FreeBody:
    """A rigid body: mass [kg], inertia [kg m^2] about its centre of mass in its own frame
    (principal moments (3,) or a matrix (3, 3)), and a viscous drag [N s/m] (0: none) whose
    rotational part is ``drag / mass`` times the inertia."""

    mass: float
    inertia: np.ndarray
    drag: float = 0.0
    _inv: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        inertia = np.asarray(self.inertia, dtype=float)
        if not (np.isfinite(self.mass) and self.mass > 0):
            raise FivelinkError(f"a free body's mass must be > 0 kg, got {self.mass}")
        if inertia.shape not in ((3,), (3, 3)):
            raise FivelinkError(f"a free body's inertia must be (3,) or (3, 3), got {inertia.shape}")
        if not (np.isfinite(self.drag) and self.drag >= 0):
            raise FivelinkError(f"a free body's drag must be >= 0 N s/m, got {self.drag}")
        object.__setattr__(self, "inertia", inertia)
        inv = 1.0 / inertia if inertia.ndim == 1 else np.linalg.inv(inertia)
        object.__setattr__(self, "_inv", inv)

    def state(self, rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
        """The state (13,) at rest at a pose."""
        return np.concatenate([position, matrix_to_quat(rotation), np.zeros(6)])

    def derivative(
        self, y: np.ndarray, rotation: np.ndarray, force: np.ndarray, moment: np.ndarray
    ) -> np.ndarray:
        """dy/dt under the net ``force`` [N] and ``moment`` [N m] about the centre of mass
        (fixed frame); ``rotation``: the matrix of ``y``'s quaternion."""
        q, v, w = y[3:7], y[7:10], y[10:13]
        mb = rotation.T @ moment
        diagonal = self.inertia.ndim == 1
        iw = self.inertia * w if diagonal else self.inertia @ w
        if self.drag:
            force = force - self.drag * v
            mb = mb - (self.drag / self.mass) * iw
        torque = mb - cross(w, iw)
        dw = self._inv * torque if diagonal else self._inv @ torque
        return np.concatenate([v, quat_rate(q, w), force / self.mass, dw])

    def rhs(self, wrench: WrenchFn) -> Callable[[float, np.ndarray], np.ndarray]:
        """The right-hand side ``f(t, y)`` of the body under a model's ``wrench``."""

        def f(t: float, y: np.ndarray) -> np.ndarray:
            rot = quat_to_matrix(y[3:7])
            force, moment = wrench(t, rot, y[0:3])
            return self.derivative(y, rot, force, moment)

        return f


class Trajectory(NamedTuple):
    """An integrator's output: sample times [s], poses, states (None for :func:`drift`), the
    right-hand side's (or wrench's) evaluations, the wall time [s], and the time a stop event
    ended the run (None: it ran to the end)."""

    t: np.ndarray  # (n,)
    rotations: np.ndarray  # (n, 3, 3)
    positions: np.ndarray  # (n, 3) [m]
    states: np.ndarray | None  # (n, 13)
    n_rhs: int
    wall_s: float
    stopped_at: float | None


class _Progress:
    """A tqdm bar in simulated milliseconds on stderr, or nothing."""

    def __init__(self, on: bool, t_end: float) -> None:
        self.bar = None
        if on:
            from tqdm import tqdm

            self.bar = tqdm(total=round(t_end * 1000), unit="ms", desc="simulated", leave=False)

    def at(self, t: float) -> None:
        if self.bar is not None:
            self.bar.update(round(t * 1000) - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


#: The integration methods of :func:`integrate` (``scipy.integrate.solve_ivp``'s).
METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")


class _Diverged(Exception):
    """The right-hand side was not finite at ``t`` [s] (stops ``solve_ivp`` at once: LSODA
    would otherwise loop on an infinite derivative)."""

    def __init__(self, t: float) -> None:
        super().__init__(t)
        self.t = float(t)


def check_times(t_out: Sequence[float] | np.ndarray) -> np.ndarray:
    """Output times [s] as an array: at least one, finite, strictly increasing; else one
    :class:`~fivelink.exceptions.InvalidValue` saying which."""
    try:
        t = np.asarray(t_out, dtype=float)
    except (TypeError, ValueError):
        raise InvalidValue(f"output times must be numbers of seconds, got {t_out!r}") from None
    if t.ndim != 1 or t.size == 0:
        raise InvalidValue(f"output times must be a non-empty list of seconds, got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        k = int(np.argmin(np.isfinite(t)))
        raise InvalidValue(f"output times must be finite, got {t[k]} at {k} (of {t.size})")
    if np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(t) <= 0))
        raise InvalidValue(
            f"output times must increase, got {t[k]:g} s then {t[k + 1]:g} s (at {k}, {k + 1})"
        )
    return t


def integrate(
    rhs: Callable[[float, np.ndarray], np.ndarray],
    y0: np.ndarray,
    t_out: Sequence[float] | np.ndarray,
    *,
    method: str | type = "RK45",
    rtol: float = 1e-3,
    atol: float | np.ndarray = 1e-6,
    max_step: float = np.inf,
    pieces: Sequence[float] | np.ndarray | None = None,
    after_piece: PoseFn | None = None,
    stop: Callable[[float, np.ndarray, np.ndarray], bool] | None = None,
    progress: bool = False,
    what: str = "the",
) -> Trajectory:
    """Integrate ``dy/dt = rhs(t, y)`` (a free body's state: position, quaternion, velocity,
    angular velocity) from ``y0`` at ``t_out[0]`` to ``t_out[-1]`` with ``solve_ivp``.

    Without ``pieces``, each output interval is one ``solve_ivp`` call that starts with the
    last accepted step of the one before, and the sample is its end state: ``stop(t, rotation,
    position)``, checked at every output time from the first, ends the run there. With
    ``pieces`` (increasing times from ``t_out[0]`` to ``t_out[-1]``), each piece is one call
    with dense output, the samples are interpolated in it, and ``after_piece(t, rotation,
    position)`` runs at its end (a model updating itself between pieces). ``what`` names the
    model in errors; a failed step is a :class:`FivelinkError` with its time.
    """
    from scipy.integrate import OdeSolver, solve_ivp

    solver_class = isinstance(method, type) and issubclass(method, OdeSolver)
    if not solver_class and method not in METHODS:  # a name, or solve_ivp's OdeSolver class
        raise UnknownName("integration method", str(method), METHODS)
    t_out = check_times(t_out)
    if pieces is not None:
        edges = np.asarray(pieces, dtype=float)
        if stop is not None:
            raise FivelinkError("a stop event is checked between output times: not with pieces")
        if edges[0] != t_out[0] or edges[-1] != t_out[-1] or np.any(np.diff(edges) <= 0):
            raise FivelinkError(
                f"pieces must increase from t_out[0] = {t_out[0]} s to t_out[-1] = "
                f"{t_out[-1]} s, got {edges.tolist()}"
            )
    counter = [0]

    def counted(t: float, y: np.ndarray) -> np.ndarray:
        counter[0] += 1
        dy = np.asarray(rhs(t, y), dtype=float)
        # NaN or inf anywhere makes the sum non-finite (Python's sum: ~0.5 us); a sum that
        # overflows from finite values is told apart by the element-wise test
        if not math.isfinite(sum(dy.tolist())) and not np.isfinite(dy).all():
            raise _Diverged(t)
        return dy

    bar = _Progress(progress, float(t_out[-1]))
    ts, ys = [float(t_out[0])], [np.asarray(y0, dtype=float)]
    stopped = None
    wall = time.perf_counter()

    def solve(t0: float, t1: float, y: np.ndarray, **kw):
        try:
            sol = solve_ivp(
                counted, (t0, t1), y, method=method, rtol=rtol, atol=atol, max_step=max_step, **kw
            )
        except _Diverged as exc:
            raise FivelinkError(
                f"{what} simulation diverged at t = {exc.t:.6g} s: the state's derivative is "
                "not a finite number (NaN or infinite forces)"
            ) from None
        if not sol.success:
            at = float(sol.t[-1]) if sol.t.size else t0  # the last accepted step
            raise FivelinkError(
                f"{what} simulation did not converge at t = {at:.6g} s: {sol.message}"
            )
        return sol

    try:
        if pieces is None:
            first_step: float | None = None
            for k in range(len(t_out)):
                if k:
                    gap = float(t_out[k] - t_out[k - 1])
                    step = None if first_step is None else min(first_step, gap)
                    sol = solve(t_out[k - 1], t_out[k], ys[-1], first_step=step)
                    steps = np.diff(sol.t)
                    first_step = float(steps[-1]) if steps.size and steps[-1] > 0 else None
                    ts.append(float(sol.t[-1]))
                    ys.append(sol.y[:, -1])
                    bar.at(ts[-1])
                if stop is not None and stop(ts[-1], quat_to_matrix(ys[-1][3:7]), ys[-1][0:3]):
                    stopped = ts[-1]
                    break
        else:
            state = ys[0]
            # each later output time in exactly one piece, (edges[j], edges[j + 1]]
            piece_of = np.searchsorted(edges, t_out[1:], side="left") - 1
            for j, (t0, t1) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
                sol = solve(float(t0), float(t1), state, dense_output=True)
                for tk in t_out[1:][piece_of == j]:
                    ys.append(sol.sol(tk))
                    ts.append(float(tk))
                state = sol.y[:, -1]
                if after_piece is not None:
                    after_piece(float(t1), quat_to_matrix(state[3:7]), state[0:3])
                bar.at(float(t1))
    finally:
        bar.close()
    wall = time.perf_counter() - wall
    y = np.array(ys)
    rots = np.array([quat_to_matrix(s[3:7]) for s in y])
    return Trajectory(np.array(ts), rots, y[:, 0:3].copy(), y, counter[0], wall, stopped)


def drift(
    body: FreeBody,
    wrench: WrenchFn,
    rotation: np.ndarray,
    position: np.ndarray,
    *,
    dt: float,
    t_end: float,
    out_every: int = 1,
    update_every: int | None = None,
    after_update: PoseFn | None = None,
    progress: bool = False,
    what: str = "the",
) -> Trajectory:
    """The quasi-static explicit Euler scheme: inertia dropped, the body moves at the drag's
    terminal velocity under the net wrench, ``v = F / b`` and ``omega = (b/m I)^-1 M`` (body
    frame), for ``round(t_end / dt)`` steps of ``dt`` [s] from rest at a pose. A sample every
    ``out_every`` steps and at the end; ``after_update(t, rotation, position)`` every
    ``update_every`` steps. A non-finite position is a :class:`FivelinkError`."""
    if not body.drag:
        raise FivelinkError("the quasi-static scheme needs a free body with drag > 0")
    b_rot = (body.drag / body.mass) * body.inertia
    b_rot = np.diag(b_rot) if b_rot.ndim == 1 else b_rot
    n_steps = int(round(t_end / dt))
    r, c = rotation.copy(), position.copy()
    rs, cs, ts = [rotation], [position], [0.0]
    bar = _Progress(progress, t_end)
    wall = time.perf_counter()
    try:
        for k in range(1, n_steps + 1):
            force, moment = wrench((k - 1) * dt, r, c)
            v = force / body.drag
            w_world = r @ np.linalg.solve(b_rot, r.T @ moment)
            c = c + dt * v
            r = rotvec_to_matrix(dt * w_world) @ r
            if not np.all(np.isfinite(c)):
                raise FivelinkError(
                    f"{what} explicit Euler integration diverged at t = {k * dt:.2f} s"
                )
            if after_update is not None and update_every and k % update_every == 0:
                after_update(k * dt, r, c)
            if k % out_every == 0 or k == n_steps:
                rs.append(r.copy())
                cs.append(c.copy())
                ts.append(k * dt)
            bar.at(k * dt)
    finally:
        bar.close()
    wall = time.perf_counter() - wall
    return Trajectory(np.array(ts), np.array(rs), np.array(cs), None, n_steps, wall, None)


def relax(
    net: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
    position: np.ndarray,
    *,
    mass: float,
    inertia: float,
    damping: float,
    duration: float,
    rtol: float = 1e-6,
    atol: float = 1e-10,
) -> tuple[np.ndarray, np.ndarray]:
    """Dynamic relaxation toward a static equilibrium: the body, its orientation a rotation
    vector from the start (rates taken as its derivative: an artificial settling, not the
    dynamics), under ``net(rotvec, position)`` (force [N], moment [N m]) and a viscous
    damping at the rate ``damping`` [1/s] for ``duration`` [s] (RK45); returns the final
    (position [m], rotation vector [rad]). ``inertia``: one moment [kg m^2]."""
    from scipy.integrate import solve_ivp

    def f(_t, y):
        p, rv, v, w = y[0:3], y[3:6], y[6:9], y[9:12]
        fo, mo = net(rv, p)
        acc = (fo - damping * mass * v) / mass
        dw = (mo - damping * inertia * w) / inertia
        return np.concatenate([v, w, acc, dw])

    y0 = np.concatenate([position, np.zeros(9)])
    sol = solve_ivp(f, (0.0, duration), y0, method="RK45", rtol=rtol, atol=atol)
    if not sol.success:
        raise FivelinkError(f"the equilibrium settling did not converge: {sol.message}")
    return sol.y[0:3, -1], sol.y[3:6, -1]


@dataclass(frozen=True)
class Simulation:
    """A free body's run: output times [s], its pose per time, the integrator's name and the
    run's cost (wall time [s], right-hand side evaluations). Each model's record extends it."""

    t: np.ndarray
    rotations: np.ndarray  # (n, 3, 3)
    positions: np.ndarray  # (n, 3) [m], centre of mass in the fixed frame
    method: str
    wall_s: float
    n_rhs: int

    @property
    def intact(self) -> slice:
        """The samples a tail statistic reads (all; a model cuts at its stop event)."""
        return slice(None)

    def tail(self, key: str, window: float) -> tuple[float, float, float]:
        """A sampled quantity ``key`` (an attribute of shape (n,)) over the last ``window``
        [s] of :attr:`intact`: its last value, its mean and its oscillation's amplitude (half
        its range), in its own unit."""
        k = self.intact
        t, x = self.t[k], getattr(self, key)[k]
        w = t >= t[-1] - window - 1e-12
        return float(x[-1]), float(x[w].mean()), float(0.5 * (x[w].max() - x[w].min()))

    def cost_dict(self) -> dict:
        """The run's length and cost: ``simulated_s``, ``wall_s``, ``rhs_evaluations``."""
        return {
            "simulated_s": float(self.t[-1]),
            "wall_s": self.wall_s,
            "rhs_evaluations": self.n_rhs,
        }

    def to_dict(self) -> dict:
        """Times ``t_s``, the centre's path ``com_mm`` [mm], the method and the cost."""
        return {
            "t_s": self.t.tolist(),
            "com_mm": (self.positions / MM).tolist(),
            "method": self.method,
            **self.cost_dict(),
        }
