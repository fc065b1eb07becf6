"""Pluggable aerodynamic models (``aero_model=``) in plant, nlplant and simulate."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from f16_model import AircraftParams, Controls, State, atmosphere, nlplant, plant
from f16_model.aero_model import AERO_OUTPUT_NAMES, AeroContext, table_aero_model
from f16_model.errors import AeroModelError, F16Error, InputError, OutOfTableRangeError
from f16_model.manoeuvres import doublet, three_two_one_one
from f16_model.simulate import OUTPUT_CHANNELS, simulate
from f16_model.trim import trim

PLANT_FIELDS = ("xdot", "nx_g", "ny_g", "nz_g", "mach", "qbar_psf", "ps_psf",
                "udot_fps2", "vdot_fps2", "wdot_fps2", "ax_fps2", "ay_fps2", "az_fps2")


def _random_batch(shape, seed=0):
    rng = np.random.default_rng(seed)
    u = lambda lo, hi: rng.uniform(lo, hi, shape)  # noqa: E731
    s = State(npos_ft=u(-1e3, 1e3), epos_ft=u(-1e3, 1e3), alt_ft=u(0, 40000),
              phi_rad=u(-0.5, 0.5), theta_rad=u(-0.5, 0.5), psi_rad=u(-0.5, 0.5),
              vt_fps=u(300, 900), alpha_rad=np.radians(u(-10, 40)),
              beta_rad=np.radians(u(-20, 20)), p_rps=u(-1, 1), q_rps=u(-1, 1),
              r_rps=u(-1, 1))
    c = Controls(thrust_lbf=u(1000, 19000), elevator_deg=u(-25, 25),
                 aileron_deg=u(-21.5, 21.5), rudder_deg=u(-30, 30), lef_deg=u(0, 25))
    return s, c


def _assert_plant_equal(a, b):
    for k in PLANT_FIELDS:
        assert np.array_equal(getattr(a, k), getattr(b, k)), k
    for k in a.coefficients.names():
        assert np.array_equal(getattr(a.coefficients, k), getattr(b.coefficients, k)), k


FIDELITIES = {
    "hifi": "hifi",
    "lofi": "lofi",
    "mixed": np.random.default_rng(5).integers(0, 2, (4, 25)).astype(bool),
}


@pytest.mark.parametrize("fidelity", list(FIDELITIES))
def test_table_model_plant_bit_identical(fidelity):
    fid = FIDELITIES[fidelity]
    s, c = _random_batch((4, 25), seed=1)
    # per-row weight and c.g., so the moment transfer is exercised row by row
    p = AircraftParams().with_weight(np.linspace(18000, 28000, 25),
                                     np.linspace(0.25, 0.38, 25))
    ref = plant(s, c, p, fidelity=fid)
    got = plant(s, c, p, fidelity=fid, aero_model=table_aero_model())
    _assert_plant_equal(ref, got)
    assert got.xdot.shape == (4, 25, 12)


@pytest.mark.parametrize("flags", ["hifi", "lofi", "mixed"])
def test_table_model_nlplant_bit_identical(flags):
    s, c = _random_batch((300,), seed=2)
    xu = np.concatenate([s.to_array(), c.to_array(), np.zeros((300, 1))], axis=-1)
    xu[:, 17] = {"hifi": 1.0, "lofi": 0.0,
                 "mixed": np.random.default_rng(3).integers(0, 2, 300)}[flags]
    xu = xu.reshape(3, 100, 18)
    assert np.array_equal(nlplant(xu), nlplant(xu, aero_model=table_aero_model()))


def test_forced_fidelity_and_clamp_bit_identical():
    s, c = _random_batch((50,), seed=4)
    # a forced build-up overrides the plant's fidelity
    assert np.array_equal(plant(s, c, fidelity="hifi", aero_model=table_aero_model("lofi")).xdot,
                          plant(s, c, fidelity="lofi").xdot)
    # out-of-table queries: clamped identically, or the same error (same batch index)
    s = s.replace(alpha_rad=np.where(np.arange(50) == 7, np.radians(60.0), s.alpha_rad))
    _assert_plant_equal(plant(s, c, out_of_range="clamp"),
                        plant(s, c, out_of_range="clamp", aero_model=table_aero_model()))
    with pytest.raises(OutOfTableRangeError) as e1:
        plant(s, c)
    with pytest.raises(OutOfTableRangeError) as e2:
        plant(s, c, aero_model=table_aero_model())
    assert e1.value.index == e2.value.index == (7,)


@pytest.fixture(scope="module")
def flights():
    r = trim(np.array([450.0, 600.0, 750.0]), np.array([8000.0, 15000.0, 25000.0]))
    t = np.arange(201) * 0.01
    cmd = np.repeat(r.controls.to_array()[:, None, :4], t.size, axis=1)
    cmd[:, :, 1] += three_two_one_one(t, 2.0, 0.2, start_s=0.2)
    cmd[:, :, 2] += doublet(t, 3.0, 0.3, start_s=0.5)
    cmd[:, :, 3] += doublet(t, 4.0, 0.3, start_s=1.0)
    return r, cmd


@pytest.mark.parametrize("fidelity, lef, actuators", [
    ("hifi", "dynamic", "default"), ("mixed", "dynamic", "default"), ("hifi", "static", None),
])
def test_table_model_simulate_bit_identical(flights, fidelity, lef, actuators):
    r, cmd = flights
    fid = "hifi" if fidelity == "hifi" else np.array([True, False, True])
    kw = {"fidelity": fid, "lef": lef}
    if actuators is None:
        kw["actuators"] = None
    ref = simulate(r.state, cmd, **kw)
    got = simulate(r.state, cmd, aero_model=table_aero_model(), **kw)
    for k in ("x", "u", "u_cmd", "xdot"):
        assert np.array_equal(getattr(ref, k), getattr(got, k)), k
    for k in OUTPUT_CHANNELS:
        assert np.array_equal(ref.outputs[k], got.outputs[k]), k
    for k in ref.coefficients.names():
        assert np.array_equal(getattr(ref.coefficients, k), getattr(got.coefficients, k)), k
    assert np.ptp(ref.x[:, :, 9]) > 0.01          # the flight really manoeuvred
    assert np.ptp(ref.u[0, :, 4]) > 0.01          # and the dynamic flap moved


CONST = np.array([-0.02, 0.05, -0.6, 0.004, -0.03, 0.006])   # cx, cy, cz, cl, cm_ref, cn_ref


def _constant_model(state, controls, ctx):
    assert isinstance(ctx, AeroContext)
    n = state.alpha_rad.shape[0]
    return np.broadcast_to(CONST, (n, 6))


def test_constant_model_matches_hand_computation():
    """Zero rates, so the Euler equations reduce to J^-1 (L, M, N); rtol 1e-12."""
    s = State(alt_ft=np.array([5000.0, 20000.0]), vt_fps=np.array([500.0, 700.0]),
              alpha_rad=np.array([0.05, 0.1]), beta_rad=np.array([0.02, -0.03]),
              theta_rad=0.05)
    c = Controls(thrust_lbf=np.array([3000.0, 6000.0]), elevator_deg=-2.0)
    p = AircraftParams().with_weight(25000.0, 0.27)
    out = plant(s, c, p, aero_model=_constant_model)

    qbar = atmosphere(s.alt_ft, s.vt_fps).qbar_psf
    qs = qbar * p.s_ft2
    cx, cy, cz, cl, cm_ref, cn_ref = CONST
    dx = p.xcg_ref - p.xcg                        # reference point aft of the c.g.: > 0
    cm = cm_ref + cz * dx
    cn = cn_ref - cy * dx * p.cbar_ft / p.b_ft
    tol = {"rtol": 1e-12, "atol": 0}
    assert_allclose(out.qbar_psf, qbar, **tol)
    assert_allclose(out.coefficients.cm, cm, **tol)
    assert_allclose(out.coefficients.cn, cn, **tol)
    assert_allclose(out.coefficients.cm_ref, cm_ref, **tol)
    # body forces at the c.g. (aerodynamic + thrust) over mass
    m = p.mass_slug
    assert_allclose(out.ax_fps2, (qs * cx + c.thrust_lbf) / m, **tol)
    assert_allclose(out.ay_fps2, qs * cy / m, **tol)
    assert_allclose(out.az_fps2, qs * cz / m, **tol)
    # moments at the c.g. -> angular accelerations
    roll, pitch, yaw = qs * p.b_ft * cl, qs * p.cbar_ft * cm, qs * p.b_ft * cn
    jx, jy, jz, jxz = p.jx_slugft2, p.jy_slugft2, p.jz_slugft2, p.jxz_slugft2
    den = jx * jz - jxz ** 2
    assert_allclose(out.xdot[:, 9], (jz * roll + jxz * yaw) / den, **tol)
    assert_allclose(out.xdot[:, 10], pitch / jy, **tol)
    assert_allclose(out.xdot[:, 11], (jx * yaw + jxz * roll) / den, **tol)


def test_model_sees_plant_units_and_context():
    seen = {}

    def spy(state, controls, ctx):
        seen.update(state=state, controls=controls, ctx=ctx)
        return np.zeros((state.alpha_rad.shape[0], 6))

    s, c = _random_batch((2, 3), seed=6)
    plant(s, c, fidelity="lofi", out_of_range="clamp", aero_model=spy)
    assert seen["state"].alpha_rad.shape == (6,)
    assert np.array_equal(seen["state"].alpha_rad, s.alpha_rad.ravel())   # rad, C order
    assert np.array_equal(seen["controls"].elevator_deg, c.elevator_deg.ravel())
    ctx = seen["ctx"]
    assert ctx.hifi is False and ctx.out_of_range == "clamp"
    assert_allclose(ctx.qbar_psf, atmosphere(s.alt_ft, s.vt_fps).qbar_psf.ravel(), rtol=1e-15)
    assert ctx.params["xcg_ref"] == 0.35


@pytest.mark.parametrize("bad, match", [
    (lambda n: np.zeros((n, 5)), r"shape \(8, 5\); it must have shape \(8, 6\)"),
    (lambda n: np.zeros((6, n)), r"shape \(6, 8\); it must have shape \(8, 6\)"),
    (lambda n: tuple(np.zeros(n) for _ in range(6)), r"shape \(6, 8\)"),
    (lambda n: np.zeros(6), r"shape \(6,\)"),
    (lambda n: None, r"returned None"),
    (lambda n: "abc", r"not a numeric array"),
])
def test_bad_output_shape_raises(bad, match):
    s, c = _random_batch((2, 4), seed=7)
    with pytest.raises(AeroModelError, match=match):
        plant(s, c, aero_model=lambda st, co, ctx: bad(st.alpha_rad.shape[0]))


def test_bad_output_nan_inf_names_row_and_column():
    s, c = _random_batch((2, 4), seed=8)

    def nan_model(state, controls, ctx):
        out = np.zeros((state.alpha_rad.shape[0], 6))
        out[5, 4] = np.nan
        return out

    with pytest.raises(AeroModelError) as e:
        plant(s, c, aero_model=nan_model)
    err = e.value
    assert isinstance(err, InputError) and isinstance(err, F16Error)
    assert err.index == (1, 1) and err.channel == "cm_ref" == AERO_OUTPUT_NAMES[4]
    assert "NaN" in str(err) and "cm_ref" in str(err)

    xu = np.zeros((8, 18))
    xu[:, 6] = 500.0
    with pytest.raises(AeroModelError, match="inf.*'cz'.*batch index \\(3,\\)"):
        nlplant(xu, aero_model=lambda st, co, ctx: np.where(
            np.arange(8)[:, None] * np.eye(6)[2] == 3, np.inf, 0.0))


def test_nan_mid_flight_names_flight_and_time(flights):
    r, cmd = flights
    tables = table_aero_model()

    def failing(state, controls, ctx):
        out = tables(state, controls, ctx)
        if out.shape[0] == 3:                     # integration pass, one row per flight
            out[1, 0] = np.where(state.npos_ft[1] > 300.0, np.nan, out[1, 0])
        return out

    with pytest.raises(AeroModelError) as e:
        simulate(r.state, cmd[:, :101], aero_model=failing)
    err = e.value
    assert err.index == (1,)
    assert "flight 1 between t = " in str(err) and "NaN" in str(err)
    t0 = float(str(err).split("between t = ")[1].split(" ")[0])
    assert 0.4 < t0 < 0.6                       # ~ 300 ft / 600 ft/s


def test_nan_in_logging_pass_names_flight_and_time(flights):
    r, cmd = flights
    tables = table_aero_model()

    def failing(state, controls, ctx):
        out = tables(state, controls, ctx)
        if out.shape[0] > 3:                      # logging pass: flight-major samples
            out[2 * 51 + 40, 3] = np.nan
        return out

    with pytest.raises(AeroModelError, match=r"flight 2 at t = 0\.400 s"):
        simulate(r.state, cmd[:, :51], aero_model=failing)


def test_bad_table_model_arguments():
    with pytest.raises(InputError):
        table_aero_model("medium")
    with pytest.raises(InputError):
        table_aero_model(out_of_range="wrap")
