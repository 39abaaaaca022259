"""The Nomoto vehicle: its simulation against closed forms, and its input checks.

    dx/dt = V cos psi,  dy/dt = V sin psi,  dpsi/dt = r,  dr/dt = (K u - r) / T

With a constant rudder u and r(0) = r0 the turn-rate equation is linear with the
closed form r(t) = K u + (r0 - K u) e^{-t/T}, so psi(t) = psi0 + K u t + (r0 - K u) T
(1 - e^{-t/T}); the position is the integral of V (cos psi, sin psi), computed here by
adaptive quadrature of that closed-form heading.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from infmcm.errors import ModelError
from infmcm.mcm import NomotoVehicle

UNIT = 100.0  # metres per length unit (hectometres)


def closed_form(v: NomotoVehicle, u: float, t):
    """(psi(t), r(t)) for a constant rudder u from the vehicle's start state."""
    t = np.asarray(t, dtype=float)
    decay = np.exp(-t / v.T)
    r = v.K * u + (v.turn_rate0 - v.K * u) * decay
    psi = v.heading0 + v.K * u * t + (v.turn_rate0 - v.K * u) * v.T * (1.0 - decay)
    return psi, r


def quad_position(v: NomotoVehicle, u: float, t_end: float):
    """(x, y) at t_end for a constant rudder u: adaptive quadrature of V (cos psi, sin psi)
    along the closed-form heading."""
    V = v.speed(UNIT)
    xs = v.x0 + quad(lambda s: V * math.cos(closed_form(v, u, s)[0]), 0.0, t_end, limit=200)[0]
    ys = v.y0 + quad(lambda s: V * math.sin(closed_form(v, u, s)[0]), 0.0, t_end, limit=200)[0]
    return xs, ys


def test_constant_rudder_turn_rate_approaches_K_u_with_time_constant_T():
    v = NomotoVehicle(x0=3.0, y0=-2.0, heading0=0.4)  # K = 5 1/s, T = 0.5 s, r0 = 0
    u = math.radians(10.0)
    t = np.linspace(0.0, 6.0, 241)
    x, y, psi, r = v.simulate(t, lambda s: u, UNIT)
    psi_ref, r_ref = closed_form(v, u, t)
    np.testing.assert_allclose(r, r_ref, rtol=0, atol=1e-8)
    np.testing.assert_allclose(psi, psi_ref, rtol=0, atol=1e-8)
    # the time constant: after one T the rate has covered 1 - 1/e of the way to K u,
    # after 10 T it is there
    k_T = np.argmin(np.abs(t - v.T))
    assert t[k_T] == pytest.approx(v.T)
    assert r[k_T] == pytest.approx(v.K * u * (1.0 - math.exp(-1.0)), rel=1e-7)
    assert r[-1] == pytest.approx(v.K * u, rel=1e-5)
    # position: the integral of V (cos psi, sin psi) along the closed-form heading
    for k in range(0, len(t), 40):
        assert (x[k], y[k]) == pytest.approx(quad_position(v, u, t[k]), abs=1e-9)


def test_initial_turn_rate_decays_to_the_rudders_rate():
    v = NomotoVehicle(K=2.0, T=1.5, turn_rate0=0.2, heading0=-1.0)
    u = -0.05
    t = np.linspace(0.0, 10.0, 101)
    _, _, psi, r = v.simulate(t, lambda s: u, UNIT)
    psi_ref, r_ref = closed_form(v, u, t)
    np.testing.assert_allclose(r, r_ref, atol=1e-8)
    np.testing.assert_allclose(psi, psi_ref, atol=1e-8)


def test_time_varying_rudder_is_followed():
    """A rudder step at t = 2 s: before it the vehicle runs straight, after it the rate
    follows K u (1 - e^{-(t - 2)/T})."""
    v = NomotoVehicle()
    u = 0.1
    t = np.linspace(0.0, 5.0, 501)
    _, _, psi, r = v.simulate(t, lambda s: u if s >= 2.0 else 0.0, UNIT)
    before = t <= 2.0
    np.testing.assert_allclose(r[before], 0.0, atol=1e-12)
    after = t >= 2.0
    np.testing.assert_allclose(r[after], v.K * u * (1.0 - np.exp(-(t[after] - 2.0) / v.T)), atol=1e-6)


@pytest.mark.parametrize("heading_deg", [30.0, -100.0])
def test_straight_run_moves_V_t_along_the_start_heading(heading_deg):
    h = math.radians(heading_deg)
    v = NomotoVehicle(speed_mps=2.5, x0=14.5, y0=15.0, heading0=h)
    t = np.linspace(0.0, 400.0, 81)
    x, y, psi, r = v.simulate(t, lambda s: 0.0, UNIT)
    V = 2.5 / UNIT  # 0.025 hectometres per second
    np.testing.assert_allclose(x, 14.5 + V * t * math.cos(h), atol=1e-9)
    np.testing.assert_allclose(y, 15.0 + V * t * math.sin(h), atol=1e-9)
    np.testing.assert_allclose(psi, h, atol=1e-12)
    np.testing.assert_allclose(r, 0.0, atol=1e-12)
    # 400 s at 2.5 m/s is 1 km, 10 length units
    assert math.hypot(x[-1] - x[0], y[-1] - y[0]) == pytest.approx(10.0, rel=1e-10)


def test_speed_is_in_length_units_per_second():
    v = NomotoVehicle(speed_mps=2.5)
    assert v.speed(100.0) == pytest.approx(0.025)
    assert v.speed(1.0) == pytest.approx(2.5)
    t = np.linspace(0.0, 10.0, 11)
    x_m = v.simulate(t, lambda s: 0.0, 1.0)[0]
    assert x_m[-1] - x_m[0] == pytest.approx(25.0)


def test_rhs_matches_the_simulated_derivative():
    v = NomotoVehicle(K=3.0, T=0.8)
    state = (1.0, 2.0, 0.7, 0.05)
    f = v.rhs(state, 0.1, UNIT)
    V = v.speed(UNIT)
    assert f == pytest.approx((V * math.cos(0.7), V * math.sin(0.7), 0.05, (3.0 * 0.1 - 0.05) / 0.8))


def test_angles_are_converted_from_degrees():
    v = NomotoVehicle(rudder_max_deg=30.0, turn_rate_max_deg_s=3.0)
    assert v.rudder_max == pytest.approx(math.pi / 6)
    assert v.turn_rate_max == pytest.approx(math.radians(3.0))
    assert NomotoVehicle().turn_rate_max is None


@pytest.mark.parametrize(
    "field, value",
    [
        ("speed_mps", 0.0),
        ("speed_mps", -2.5),
        ("speed_mps", float("nan")),
        ("K", 0.0),
        ("K", "5"),
        ("T", -0.5),
        ("T", float("inf")),
        ("rudder_max_deg", 0.0),
        ("rudder_max_deg", True),
        ("turn_rate_max_deg_s", 0.0),
        ("turn_rate_max_deg_s", -3.0),
        ("x0", float("nan")),
        ("y0", float("inf")),
        ("y0", None),
        ("heading0", "north"),
        ("turn_rate0", float("nan")),
    ],
)
def test_bad_fields_raise_model_error_naming_the_field(field, value):
    with pytest.raises(ModelError, match=rf"NomotoVehicle\.{field} = "):
        NomotoVehicle(**{field: value})


def test_good_edge_values_are_accepted():
    v = NomotoVehicle(x0=-3, y0=0, heading0=-math.pi, turn_rate0=-0.1, turn_rate_max_deg_s=None)
    assert v.x0 == -3 and v.turn_rate0 == -0.1


# ---------------------------------------------------------------- simulate_held
def test_held_rudder_matches_the_closed_form_and_the_step():
    """A constant rudder after a start at r0 != K u: the closed form (r, psi) to rounding
    and the position to the adaptive quadrature of its heading; a step at 2 s as the
    callable version follows it."""
    v = NomotoVehicle(K=2.0, T=1.5, turn_rate0=0.2, heading0=-1.0, x0=3.0, y0=-2.0)
    u = -0.05
    t = np.linspace(0.0, 10.0, 41)
    x, y, psi, r = v.simulate_held(t, np.array([0.0, 10.0]), np.array([u, u]), "right", UNIT)
    psi_ref, r_ref = closed_form(v, u, t)
    np.testing.assert_allclose(r, r_ref, rtol=0, atol=1e-14)
    np.testing.assert_allclose(psi, psi_ref, rtol=0, atol=1e-13)
    for k in range(0, len(t), 8):
        assert (x[k], y[k]) == pytest.approx(quad_position(v, u, t[k]), abs=1e-12)
    # 'right': u_k on (t_k-1, t_k]: knots at 0, 2, 5 with rudders 0, 0, 0.1 step at 2 s
    w = NomotoVehicle()
    t = np.linspace(0.0, 5.0, 501)
    _, _, _, r = w.simulate_held(t, np.array([0.0, 2.0, 5.0]), np.array([0.0, 0.0, 0.1]), "right", UNIT)
    after = t >= 2.0
    np.testing.assert_allclose(r[~after], 0.0, atol=1e-15)
    np.testing.assert_allclose(r[after], w.K * 0.1 * (1.0 - np.exp(-(t[after] - 2.0) / w.T)), atol=1e-13)


def piecewise_reference(v, t, kt, rudder, jumps):
    """DOP853 at tight tolerances restarted at every knot (the rudder is smooth between
    knots), the states at t; ``jumps``: the rudder is constant between knots and jumps
    at them, so each piece reads its value at its midpoint."""
    from scipy.integrate import solve_ivp

    V = v.speed(UNIT)
    edges = np.union1d(kt[(kt > t[0]) & (kt < t[-1])], [t[0], t[-1]])
    s0 = np.array([v.x0, v.y0, v.heading0, v.turn_rate0])
    out = np.empty((4, t.size))
    out[:, 0] = s0
    for a, b in zip(edges[:-1], edges[1:]):
        held = rudder(0.5 * (a + b))

        def f(s, z):
            u = held if jumps else rudder(s)
            return [V * math.cos(z[2]), V * math.sin(z[2]), z[3], (v.K * u - z[3]) / v.T]

        sol = solve_ivp(f, (a, b), s0, rtol=1e-12, atol=1e-13, method="DOP853", dense_output=True)
        sel = np.nonzero((t > a) & (t <= b))[0]
        if sel.size:
            out[:, sel] = sol.sol(t[sel])
        s0 = sol.y[:, -1]
    return out


@pytest.mark.parametrize("hold", ["right", "linear"])
def test_held_rudder_agrees_with_the_adaptive_integration(hold):
    """A rudder that changes at 120 knots over 600 s (not on the output grid): the
    closed-form pieces agree with DOP853 at tight tolerances restarted at each knot,
    for both holds."""
    v = NomotoVehicle(x0=14.5, y0=15.0, heading0=0.3)
    rng = np.random.default_rng(4)
    kt = np.sort(np.concatenate(([0.0, 600.0], rng.uniform(0.0, 600.0, 118))))
    ku = rng.uniform(-0.4, 0.4, kt.size) * v.rudder_max
    t = np.linspace(0.0, 600.0, 157)
    if hold == "right":
        def rudder(s):
            return ku[min(int(np.searchsorted(kt, s, side="left")), kt.size - 1)]
    else:
        def rudder(s):
            return float(np.interp(s, kt, ku))
    ref = piecewise_reference(v, t, kt, rudder, jumps=hold == "right")
    got = v.simulate_held(t, kt, ku, hold, UNIT)
    # positions in length units of 100 m: agreement to a micrometre and better
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-8)


def test_held_rudder_checks_its_input():
    v = NomotoVehicle()
    t = np.linspace(0.0, 10.0, 5)
    with pytest.raises(ModelError, match="hold"):
        v.simulate_held(t, [0.0, 10.0], [0.0, 0.0], "left", UNIT)
    with pytest.raises(ModelError, match="knot"):
        v.simulate_held(t, [0.0, 10.0], [0.0, float("nan")], "right", UNIT)
    with pytest.raises(ModelError, match="increase"):
        v.simulate_held(t[::-1], [0.0, 10.0], [0.0, 0.0], "right", UNIT)
