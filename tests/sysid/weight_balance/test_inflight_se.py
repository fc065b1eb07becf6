"""Standard errors of the in-flight estimates: they match the spread of repeated flights,
also when the per-sample errors are correlated in time.

Cheap: synthetic steady records and a linear stand-in for the trained networks (no
simulation, no training). The simulated-flight figures are in docs/weight-balance.md.
"""

import numpy as np
import pandas as pd
import pytest

from f16_model.units import G_DYNAMICS_FPS2
from sysid.flighttest.flightlog import FlightLog
from sysid.weight_balance import estimate, models
from sysid.weight_balance.inflight import (
    ESTIMATOR_COLUMNS,
    block_se,
    estimate_weight_balance,
    segment_scatter,
)
from sysid.weight_balance.models import S_FT2, XCG_REF, WBModelError

DT_S, SECONDS = 0.01, 30.0
ALPHA0, QBAR = 0.05, 370.0


class LinearNetworks:
    """A stand-in for trained networks: Cz and Cm_ref linear in alpha and elevator, and
    the fixed physics layers (no envelope, so nothing is checked against one)."""

    def predict(self, df):
        alpha = np.radians(df["alpha_deg"].to_numpy())
        cz = -(0.05 + 4.5 * alpha)
        cm = 0.02 * cz - (alpha - ALPHA0) + 0.002 * (df["elevator_deg"].to_numpy() + 2.0)
        w = -df["qbar_psf"].to_numpy() * S_FT2 * cz / np.cos(df["theta_rad"].to_numpy())
        return w, XCG_REF + cm / cz


def _record(seed, phi_ar=0.0, sigma_alpha_deg=0.03):
    """A steady, level record with alpha noise: AR(1) with coefficient ``phi_ar`` (0:
    white) and stationary standard deviation ``sigma_alpha_deg``; white elevator and
    accelerometer noise. One generator seeded with ``seed`` draws everything."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(SECONDS / DT_S)) + 1) * DT_S
    e = rng.standard_normal(t.size) * np.radians(sigma_alpha_deg) * np.sqrt(1 - phi_ar ** 2)
    noise = np.empty_like(e)
    noise[0] = e[0] / np.sqrt(1 - phi_ar ** 2)
    for i in range(1, t.size):
        noise[i] = phi_ar * noise[i - 1] + e[i]
    cols = {"t_s": t, "alpha_rad": ALPHA0 + noise, "mach": 0.6, "alt_ft": 10000.0,
            "qbar_psf": QBAR, "phi_rad": 0.0, "theta_rad": ALPHA0, "p_rps": 0.0,
            "q_rps": 0.0, "r_rps": 0.0,
            "az_fps2": -G_DYNAMICS_FPS2 * np.cos(ALPHA0) + 0.03 * rng.standard_normal(t.size),
            "elevator_deg": -2.0 + 0.02 * rng.standard_normal(t.size)}
    df = pd.DataFrame({c: np.broadcast_to(v, t.shape) for c, v in cols.items()})
    assert list(df.columns) == list(ESTIMATOR_COLUMNS)
    return FlightLog(df, {"test_point": f"steady_{seed}"})


def _repeated(phi_ar, seeds=40, **kwargs):
    """Segment estimates and standard errors of the same record flown ``seeds`` times."""
    rows = []
    for seed in range(seeds):
        seg = estimate_weight_balance(_record(seed, phi_ar), LinearNetworks(),
                                      **kwargs).segments
        assert len(seg) == 1
        rows.append(seg.iloc[0])
    return pd.DataFrame(rows)


@pytest.mark.parametrize("phi_ar", [0.0, 0.98])
def test_standard_errors_match_the_spread_of_repeated_flights(phi_ar):
    """White noise, and alpha noise correlated over 0.5 s (AR(1), 0.98 per 10 ms: the
    white-noise formula std/sqrt(n) is then 10 times too small)."""
    rep = _repeated(phi_ar)
    for est, se in (("weight_lbf", "weight_se_lbf"), ("xcg", "xcg_se")):
        spread = rep[est].std(ddof=1)
        ratio = rep[se].mean() / spread
        assert 0.5 < ratio < 2.0, (phi_ar, est, ratio, spread)
    if phi_ar:
        # the white-noise formula (one-sample blocks) misses the correlation
        naive = _repeated(phi_ar, se_block_s=DT_S)
        assert naive["weight_se_lbf"].mean() < 0.2 * rep["weight_lbf"].std(ddof=1)
        assert naive["xcg_se"].mean() < 0.2 * rep["xcg"].std(ddof=1)


def test_block_se_limits():
    rng = np.random.default_rng(5)
    v = rng.standard_normal(2000)
    assert block_se(v, 1) == pytest.approx(v.std(ddof=1) / np.sqrt(v.size), rel=1e-12)
    # uncorrelated samples: close to std / sqrt(n) with any block length
    assert block_se(v, 100) == pytest.approx(v.std(ddof=1) / np.sqrt(v.size), rel=0.3)
    assert np.isnan(block_se(v[:1], 100))
    # a block longer than n // 5 is cut to n // 5
    assert block_se(v[:500], 10_000) == block_se(v[:500], 100)
    with pytest.raises(WBModelError, match="se_block_s must be a positive number"):
        estimate_weight_balance(_record(0), LinearNetworks(), se_block_s=0.0)


def test_segment_scatter():
    seg = pd.DataFrame({"weight_lbf": [25000.0, 25020.0, 25040.0], "xcg": [0.30, 0.31, 0.32]})
    sc = segment_scatter(seg)
    assert sc["n_segments"] == 3 and sc["weight_lbf"] == pytest.approx(25020.0)
    assert sc["weight_scatter_lbf"] == pytest.approx(20.0)
    assert sc["xcg"] == pytest.approx(0.31) and sc["xcg_scatter"] == pytest.approx(0.01)
    one = segment_scatter(seg.iloc[:1])
    assert one["n_segments"] == 1 and np.isnan(one["weight_scatter_lbf"])


def test_command_line_says_what_the_standard_errors_are(tmp_path, capsys, monkeypatch):
    """The command's output names what the standard errors hold and leave out, and the
    scatter across the segments (networks: the linear stand-in)."""
    paths = []
    for seed in (1, 2):
        path = tmp_path / f"steady_{seed}.parquet"
        _record(seed).data.to_parquet(path)           # a plain Parquet file
        paths.append(str(path))
    nets = tmp_path / "nets"
    nets.mkdir()
    (nets / "wb_models.json").write_text("{}")
    monkeypatch.setattr(models, "load_wb_models", lambda folder: LinearNetworks())
    assert estimate.main(paths + ["--models", str(nets)]) == 0
    out = capsys.readouterr().out
    assert "weight_se_lbf, xcg_se: standard errors of each segment mean" in out
    assert "leave out the networks' own error" in out
    assert "Across the 2 segments, if flown at one weight and c.g." in out
