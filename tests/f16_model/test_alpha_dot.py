"""Aerodynamic models that read alpha-dot: the plant solves the implicit equations."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from f16_model import AircraftParams, Controls, State, atmosphere, plant
from f16_model.aero_model import table_aero_model
from f16_model.errors import AeroModelError
from f16_model.simulate import simulate
from f16_model.manoeuvres import doublet
from f16_model.trim import trim

from .test_aero_model import _assert_plant_equal, _random_batch

CZ_ALPHADOT = -3.0            # per (rad/s): a lift that grows with alpha-dot


class _Lag:
    """The tables plus ``k * f(alpha_dot)`` on CZ (``f`` the identity: affine); records
    the alpha-dot of its last evaluation."""

    uses_alpha_dot = True

    def __init__(self, k, f=None):
        self.k, self.f = k, f
        self.tables = table_aero_model()
        self.seen = None

    def __call__(self, state, controls, ctx):
        assert ctx.alpha_dot_rps is not None
        out = np.array(self.tables(state, controls, ctx))
        a = ctx.alpha_dot_rps
        self.seen = np.array(a)
        out[:, 2] += self.k * (a if self.f is None else self.f(a))
        return out


def test_an_affine_alpha_dot_term_gives_the_closed_form():
    """alpha_dot = A + B*k*alpha_dot, so alpha_dot = A/(1 - B*k): A the tables' alpha-dot,
    B = d(alpha_dot)/d(CZ) = ub*qbar*S/(m*(ub^2 + wb^2)). rtol 1e-11; the model was last
    evaluated at the plant's own alpha-dot (1e-12)."""
    s, c = _random_batch((40,), seed=3)
    p = AircraftParams()
    model = _Lag(CZ_ALPHADOT)
    got = plant(s, c, p, aero_model=model)
    a_tab = plant(s, c, p).xdot[:, 7]
    ub = s.vt_fps * np.cos(s.alpha_rad) * np.cos(s.beta_rad)
    wb = s.vt_fps * np.sin(s.alpha_rad) * np.cos(s.beta_rad)
    qbar = atmosphere(s.alt_ft, s.vt_fps).qbar_psf
    b = ub * qbar * p.s_ft2 / (p.mass_slug * (ub * ub + wb * wb))
    expected = a_tab / (1.0 - b * CZ_ALPHADOT)
    assert_allclose(got.xdot[:, 7], expected, rtol=1e-11, atol=1e-13)
    assert_allclose(model.seen, got.xdot[:, 7], rtol=1e-12, atol=1e-14)
    assert np.abs(expected - a_tab).max() > 1e-3        # the term matters


def test_a_zero_term_is_the_plant_without_it_bit_for_bit():
    s, c = _random_batch((3, 20), seed=4)
    p = AircraftParams().with_weight(np.linspace(18000, 28000, 20), 0.3)
    _assert_plant_equal(plant(s, c, p, aero_model=_Lag(0.0)),
                        plant(s, c, p, aero_model=table_aero_model()))


def test_a_nonlinear_term_converges_and_batches_equal_rows():
    """A saturating term (tanh) takes more than one secant step; the result is the fixed
    point (1e-12) and each row of the batch is that row alone (1e-13)."""
    s, c = _random_batch((30,), seed=5)
    model = _Lag(-1.0, f=lambda a: np.tanh(3.0 * a))
    got = plant(s, c, aero_model=model)
    assert_allclose(model.seen, got.xdot[:, 7], rtol=1e-12, atol=1e-13)
    for i in (0, 7, 29):
        row = plant(State.from_array(s.to_array()[i:i + 1]),
                    Controls.from_array(c.to_array()[i:i + 1]), aero_model=model)
        assert_allclose(row.xdot[0], got.xdot[i], rtol=1e-13, atol=1e-13)


def test_a_term_that_cancels_the_kinematics_is_refused():
    """With k = 1/B the alpha-dot equation has no solution: the error names the row."""
    s, c = _random_batch((5,), seed=6)
    p = AircraftParams()
    ub = s.vt_fps * np.cos(s.alpha_rad) * np.cos(s.beta_rad)
    wb = s.vt_fps * np.sin(s.alpha_rad) * np.cos(s.beta_rad)
    qbar = atmosphere(s.alt_ft, s.vt_fps).qbar_psf
    b = ub * qbar * p.s_ft2 / (p.mass_slug * (ub * ub + wb * wb))

    class Singular(_Lag):
        def __call__(self, state, controls, ctx):
            out = np.array(self.tables(state, controls, ctx))
            out[:, 2] += ctx.alpha_dot_rps / b
            return out

    with pytest.raises(AeroModelError, match="alpha-dot did not converge"):
        plant(s, c, p, aero_model=Singular(0.0))


def test_simulate_flies_a_model_with_alpha_dot():
    """From a trim (alpha-dot 0: the term does not move it), an elevator doublet: the
    lag term damps the short period, a smaller alpha excursion than the tables' but
    more than half of it; the first samples are the trim (1e-12 rad)."""
    tr = trim(500.0, 10000.0)
    t = np.arange(0.0, 4.0, 0.01)
    u0 = tr.controls
    cmd = np.stack(np.broadcast_arrays(u0.thrust_lbf, u0.elevator_deg, u0.aileron_deg,
                                       u0.rudder_deg, t), axis=-1)[:, :4].astype(float)
    cmd[:, 1] += doublet(t, 2.0, 0.5, start_s=1.0)
    flown = simulate(tr.state, cmd, aero_model=_Lag(-0.5)).x[0]
    ref = simulate(tr.state, cmd).x[0]
    assert np.isfinite(flown).all()
    assert_allclose(flown[:50, 7], ref[:50, 7], rtol=0, atol=1e-12)
    d_lag, d_tab = np.ptp(flown[:, 7]), np.ptp(ref[:, 7])
    assert 0.5 * d_tab < d_lag < 0.99 * d_tab, (d_lag, d_tab)
