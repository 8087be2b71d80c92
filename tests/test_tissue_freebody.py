"""The soft-tissue models' free body, integrators and record (fivelink.tissue.freebody) and the
rigid-body helpers (fivelink.tissue.body), against closed forms and conservation laws."""

from __future__ import annotations

import numpy as np
import pytest

from fivelink.exceptions import FivelinkError
from fivelink.tissue import freebody
from fivelink.tissue.body import (
    helical_axis,
    matrix_to_rotvec,
    quat_to_matrix,
    rotvec_to_matrix,
)

MASS = 0.01  # [kg]
INERTIA = np.array([1.0, 2.0, 3.0]) * 1e-6  # [kg m^2], principal, distinct (tumbling)


def _const(force, moment):
    f, m = np.asarray(force, float), np.asarray(moment, float)
    return lambda _t, _r, _p: (f, m)


def test_torque_free_body_conserves_momentum_and_energy():
    """Euler's equations with no wrench: the world-frame angular momentum R I w and the kinetic
    energy stay constant while the body tumbles about its intermediate axis."""
    body = freebody.FreeBody(MASS, INERTIA)
    rhs = body.rhs(_const([0, 0, 0], [0, 0, 0]))
    rest = body.state(np.eye(3), np.zeros(3))
    with pytest.raises(FivelinkError, match="pieces must increase"):
        freebody.integrate(rhs, rest, [0.0, 1.0], pieces=[0.0, 0.5])
    with pytest.raises(FivelinkError, match="not with pieces"):
        freebody.integrate(rhs, rest, [0.0, 1.0], pieces=[0.0, 1.0], stop=lambda *_: False)
    y0 = body.state(np.eye(3), np.zeros(3))
    y0[10:13] = [0.1, 20.0, 0.1]  # near the unstable intermediate axis [rad/s]
    run = freebody.integrate(
        body.rhs(_const([0, 0, 0], [0, 0, 0])),
        y0,
        np.linspace(0.0, 1.0, 11),
        method="DOP853",
        rtol=1e-10,
        atol=1e-12,
    )
    assert run.states is not None
    h = [r @ (INERTIA * s[10:13]) for r, s in zip(run.rotations, run.states, strict=True)]
    e = [0.5 * s[10:13] @ (INERTIA * s[10:13]) for s in run.states]
    # to 1e-8 of |h| (the integrator's rtol 1e-10 over ~100 steps)
    scale = 1e-8 * np.linalg.norm(h[0])
    np.testing.assert_allclose(h, np.repeat([h[0]], len(h), axis=0), rtol=0, atol=scale)
    np.testing.assert_allclose(e, e[0], rtol=1e-8)
    # it did tumble: the body's axes turned well away from the start
    assert max(np.degrees(np.linalg.norm(matrix_to_rotvec(r))) for r in run.rotations) > 30


def test_constant_force_and_drag_closed_forms():
    """Constant force: p = F t^2 / 2m. With drag b: v = F/b (1 - exp(-b t / m))."""
    f = np.array([0.02, -0.01, 0.005])  # [N]
    t = np.linspace(0.0, 0.5, 6)
    free = freebody.FreeBody(MASS, INERTIA)
    run = freebody.integrate(
        free.rhs(_const(f, [0, 0, 0])),
        free.state(np.eye(3), np.zeros(3)),
        t,
        rtol=1e-10,
        atol=1e-14,
    )
    np.testing.assert_allclose(run.positions, np.outer(t**2, f) / (2 * MASS), atol=1e-12)
    b = 0.05  # [N s/m]
    damped = freebody.FreeBody(MASS, INERTIA, drag=b)
    run = freebody.integrate(
        damped.rhs(_const(f, [0, 0, 0])),
        damped.state(np.eye(3), np.zeros(3)),
        t,
        method="BDF",
        rtol=1e-9,
        atol=1e-13,
        pieces=[0.0, 0.2, 0.5],
    )
    assert run.states is not None
    v = np.outer(1 - np.exp(-b * t / MASS), f / b)
    np.testing.assert_allclose(run.states[:, 7:10], v, rtol=1e-6, atol=1e-9)


def test_full_inertia_matrix_matches_principal_moments():
    """A (3, 3) inertia equal to diag(I) gives the principal form's derivative."""
    y = np.r_[0.1, 0.2, 0.3, 0.9, 0.1, -0.3, 0.2, 1.0, 2.0, 3.0, 4.0, -5.0, 6.0]
    rot = quat_to_matrix(y[3:7])
    f, m = np.array([1.0, 2.0, 3.0]), np.array([1e-3, -2e-3, 5e-4])
    a = freebody.FreeBody(MASS, INERTIA, drag=0.3).derivative(y, rot, f, m)
    b = freebody.FreeBody(MASS, np.diag(INERTIA), drag=0.3).derivative(y, rot, f, m)
    np.testing.assert_allclose(a, b, rtol=1e-12)


def test_pieces_stop_and_progress_bookkeeping():
    """Samples at every output time; after_piece at each piece's end; a stop event ends the run
    at the first output time it holds."""
    body = freebody.FreeBody(MASS, INERTIA)
    rhs = body.rhs(_const([0.01, 0, 0], [0, 0, 0]))
    y0 = body.state(np.eye(3), np.zeros(3))
    t = np.linspace(0.0, 1.0, 11)
    ends = []
    run = freebody.integrate(
        rhs, y0, t, pieces=[0.0, 0.25, 0.5, 1.0], after_piece=lambda tk, r, p: ends.append(tk)
    )
    np.testing.assert_array_equal(run.t, t)
    assert ends == [0.25, 0.5, 1.0] and run.stopped_at is None
    # x = F t^2 / 2m passes 0.1 m at t = sqrt(0.2) = 0.447 s: the run ends at 0.5 s
    run = freebody.integrate(rhs, y0, t, stop=lambda _t, _r, p: p[0] > 0.1)
    assert run.stopped_at == pytest.approx(0.5) and run.t[-1] == pytest.approx(0.5)
    assert len(run.t) == 6 and run.n_rhs > 0


def test_drift_is_the_terminal_velocity_step():
    """The quasi-static scheme moves the centre by dt F / b per step and turns the body by
    dt (b/m I)^-1 M."""
    b = 2.0
    body = freebody.FreeBody(MASS, INERTIA, drag=b)
    f, m = np.array([0.01, 0.0, -0.02]), np.array([0.0, 0.0, 1e-7])
    run = freebody.drift(
        body, _const(f, m), np.eye(3), np.zeros(3), dt=0.01, t_end=1.0, out_every=10
    )
    np.testing.assert_allclose(run.t, np.linspace(0.0, 1.0, 11), atol=1e-12)
    np.testing.assert_allclose(run.positions[-1], f / b * 1.0, rtol=1e-12)
    angle = m[2] / (b / MASS * INERTIA[2]) * 1.0  # about z, which the body's z keeps
    np.testing.assert_allclose(matrix_to_rotvec(run.rotations[-1]), [0, 0, angle], atol=1e-12)
    assert run.n_rhs == 100 and run.states is None


def test_errors_name_the_problem():
    with pytest.raises(FivelinkError, match="mass"):
        freebody.FreeBody(0.0, INERTIA)
    with pytest.raises(FivelinkError, match="inertia"):
        freebody.FreeBody(MASS, np.ones(4))
    with pytest.raises(FivelinkError, match="drag > 0"):
        freebody.drift(
            freebody.FreeBody(MASS, INERTIA),
            _const([0, 0, 0], [0, 0, 0]),
            np.eye(3),
            np.zeros(3),
            dt=0.1,
            t_end=1.0,
        )
    body = freebody.FreeBody(MASS, INERTIA)
    rhs = body.rhs(_const([0, 0, 0], [0, 0, 0]))
    rest = body.state(np.eye(3), np.zeros(3))
    with pytest.raises(FivelinkError, match="pieces must increase"):
        freebody.integrate(rhs, rest, [0.0, 1.0], pieces=[0.0, 0.5])
    with pytest.raises(FivelinkError, match="not with pieces"):
        freebody.integrate(rhs, rest, [0.0, 1.0], pieces=[0.0, 1.0], stop=lambda *_: False)
    y0 = body.state(np.eye(3), np.array([1.0, 0.0, 0.0]))
    # dx/dt = x^2 from x = 1 blows up at t = 1 s: the step size collapses there, and the
    # error says where (the last accepted step), not where the output interval began
    with pytest.raises(FivelinkError, match=r"the test simulation did not converge at t = 0\.9"):
        freebody.integrate(
            lambda _t, y: np.r_[y[0] ** 2, np.zeros(12)], y0, [0.0, 2.0], what="the test"
        )


def _diverging(t_bad: float, value: float):
    """A right-hand side that is ``value`` (NaN, inf) after ``t_bad`` [s]."""

    def rhs(t, y):
        d = np.zeros(13)
        d[0] = value if t > t_bad else 1.0
        return d

    return rhs


@pytest.mark.parametrize("method", freebody.METHODS)
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_a_derivative_that_is_not_finite_is_an_error_on_every_method(method, value):
    # never a table of NaN rows (LSODA returned one), never a hang (LSODA looped on inf)
    rest = freebody.FreeBody(MASS, INERTIA).state(np.eye(3), np.zeros(3))
    with pytest.raises(FivelinkError, match=r"the test simulation diverged at t = 0\.[3-9]"):
        freebody.integrate(_diverging(0.3, value), rest, [0.0, 1.0], method=method, what="the test")
    with pytest.raises(FivelinkError, match="diverged"):  # with pieces too
        freebody.integrate(_diverging(0.3, value), rest, np.linspace(0, 1, 5), method=method,
                           pieces=[0.0, 0.5, 1.0], what="the test")  # fmt: skip


@pytest.mark.parametrize(
    ("t_out", "match"),
    [
        ([0.0, np.nan, 1.0], "must be finite"),
        ([0.0, np.inf], "must be finite"),
        ([0.0, -1.0], "must increase, got 0 s then -1 s"),
        ([0.0, 1.0, 0.5], "must increase"),
        ([0.0, 0.5, 0.5, 1.0], "must increase"),
        ([], "non-empty"),
        ([[0.0, 1.0]], "non-empty"),
        (["a", "b"], "numbers of seconds"),
    ],
)
def test_output_times_are_checked(t_out, match):
    from fivelink.exceptions import InvalidValue

    rest = freebody.FreeBody(MASS, INERTIA).state(np.eye(3), np.zeros(3))
    with pytest.raises(InvalidValue, match=match):
        freebody.integrate(_diverging(9.0, 0.0), rest, t_out)


def test_an_unknown_method_lists_the_valid_ones_even_with_one_output_time():
    from fivelink.exceptions import UnknownName

    rest = freebody.FreeBody(MASS, INERTIA).state(np.eye(3), np.zeros(3))
    for method in ("nope", "rk45"):
        with pytest.raises(UnknownName, match="Available: BDF, DOP853, LSODA, RK23, RK45, Radau"):
            freebody.integrate(_diverging(9.0, 0.0), rest, [0.0], method=method)


def test_each_output_time_is_sampled_once_across_pieces():
    # a time within round-off of a piece's edge belongs to one piece (was sampled twice)
    rest = freebody.FreeBody(MASS, INERTIA).state(np.eye(3), np.zeros(3))
    rhs = _diverging(9.0, 0.0)  # dx/dt = 1
    for t_out in ([0.0, 0.5 + 5e-13, 1.0], [0.0, 0.3, 0.5, 0.8, 1.0]):
        run = freebody.integrate(rhs, rest, t_out, pieces=[0.0, 0.5, 1.0])
        np.testing.assert_array_equal(run.t, t_out)
        np.testing.assert_allclose(run.positions[:, 0], t_out, atol=1e-9)


def test_helical_axis_of_a_screw_motion():
    """A rotation by 0.7 rad about a known axis line with a 3 mm slide along it."""
    n = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    c = np.array([0.01, -0.02, 0.005])
    c = c - (c @ n) * n  # the axis' point nearest the origin
    rel = rotvec_to_matrix(0.7 * n)
    r0, p0 = rotvec_to_matrix([0.1, -0.2, 0.3]), np.array([0.04, 0.01, -0.03])
    r1, p1 = rel @ r0, c + rel @ (p0 - c) + 0.003 * n
    ax = helical_axis(r0, p0, r1, p1)
    assert ax is not None
    np.testing.assert_allclose(ax.direction, n, atol=1e-12)
    np.testing.assert_allclose(ax.point, c, atol=1e-12)
    assert ax.angle == pytest.approx(0.7, abs=1e-12)
    assert ax.slide == pytest.approx(0.003, abs=1e-12)
    assert helical_axis(r0, p0, r0, p0 + 0.001) is None  # a translation has no axis
    np.testing.assert_allclose(rotvec_to_matrix(matrix_to_rotvec(r1)), r1, atol=1e-14)


def test_what_solve_ivp_takes_still_works():
    # a derivative as a list, a solver class, large finite derivatives: as solve_ivp takes them
    from scipy.integrate import RK45

    rest = freebody.FreeBody(MASS, INERTIA).state(np.eye(3), np.zeros(3))
    run = freebody.integrate(lambda _t, _y: [1.0] + [0.0] * 12, rest, [0.0, 1.0])
    assert run.positions[-1][0] == pytest.approx(1.0)
    run = freebody.integrate(_diverging(9.0, 0.0), rest, [0.0, 1.0], method=RK45)
    assert run.positions[-1][0] == pytest.approx(1.0)
    huge = np.zeros(13)
    huge[0] = huge[1] = 1e308  # finite, though their sum is not
    with np.errstate(over="ignore", invalid="ignore"):  # SciPy's step-size estimate overflows
        run = freebody.integrate(lambda _t, _y: huge, rest, [0.0, 1e-300])
    assert np.isfinite(run.states).all()


def test_the_output_times_error_is_short():
    from fivelink.exceptions import InvalidValue

    rest = freebody.FreeBody(MASS, INERTIA).state(np.eye(3), np.zeros(3))
    t = np.r_[np.linspace(0.0, 1.0, 100_000), np.nan]
    with pytest.raises(InvalidValue, match=r"got nan at 100000 \(of 100001\)") as err:
        freebody.integrate(_diverging(9.0, 0.0), rest, t)
    assert len(str(err.value)) < 100
