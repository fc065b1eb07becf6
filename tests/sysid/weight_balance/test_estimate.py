"""The `python -m sysid.wb_estimate` command line: help, and the checks that run before
any training (no networks are trained here; see test_inflight.py for estimates)."""


import numpy as np
import pandas as pd
import pytest

from f16_model.units import G_DYNAMICS_FPS2
from sysid.weight_balance import data, estimate, models
from sysid.weight_balance.estimate import main
from sysid.weight_balance.inflight import ESTIMATOR_COLUMNS, SteadyDetector


def _steady_csv(path, seconds=20.0, **changes):
    """A steady, level record with the estimator's channels, as a CSV file."""
    t = np.arange(int(round(seconds * 100)) + 1) * 0.01
    theta = 0.05
    cols = {"t_s": t, "alpha_rad": theta, "mach": 0.6, "alt_ft": 10000.0, "qbar_psf": 370.0,
            "phi_rad": 0.0, "theta_rad": theta, "p_rps": 0.0, "q_rps": 0.0, "r_rps": 0.0,
            "az_fps2": -G_DYNAMICS_FPS2 * np.cos(theta), "elevator_deg": -2.0}
    df = pd.DataFrame({c: np.broadcast_to(v, t.shape) for c, v in cols.items()})
    assert list(df.columns) == list(ESTIMATOR_COLUMNS)
    for c, v in changes.items():
        if v is None:
            df = df.drop(columns=c)
        else:
            df[c] = v(df) if callable(v) else v
    df.to_csv(path, index=False)
    return path


@pytest.fixture
def no_training(monkeypatch):
    """Training (trims and networks) raises if anything reaches it."""
    def trained(*args, **kwargs):
        raise AssertionError("the networks were trained before the logs were checked")

    monkeypatch.setattr(data, "wb_trims", trained)
    monkeypatch.setattr(models, "fit_wb", trained)


def test_train_with_a_log_missing_a_column_fails_fast(tmp_path, capsys, no_training):
    good = _steady_csv(tmp_path / "good.csv")
    bad = _steady_csv(tmp_path / "no_az.csv", az_fps2=None)
    nets = tmp_path / "nets"
    assert main([str(good), str(bad), "--models", str(nets), "--train"]) == 2
    err = capsys.readouterr().err
    assert "no_az.csv" in err and "az_fps2" in err and "lacks the column" in err
    assert not nets.exists()


def test_train_with_nan_or_no_steady_flight_fails_fast(tmp_path, capsys, no_training):
    def nan_at_500(df):
        return df.alpha_rad.where(df.index != 500, np.nan)

    nan = _steady_csv(tmp_path / "nan.csv", alpha_rad=nan_at_500)
    assert main([str(nan), "--models", str(tmp_path / "nets"), "--train"]) == 2
    err = capsys.readouterr().err
    assert "nan.csv" in err and "'alpha_rad' has 1 NaN/inf" in err
    banked = _steady_csv(tmp_path / "banked.csv", phi_rad=np.radians(30.0))
    assert main([str(banked), "--models", str(tmp_path / "nets"), "--train"]) == 2
    assert "no steady, wings-level segment" in capsys.readouterr().err
    good = _steady_csv(tmp_path / "good.csv")
    assert main([str(good), "--models", str(tmp_path / "nets"), "--train",
                 "--csv", str(tmp_path / "missing" / "out.csv")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert not (tmp_path / "nets").exists()


def test_missing_networks_without_train_mention_train(tmp_path, capsys, no_training):
    good = _steady_csv(tmp_path / "good.csv")
    assert main([str(good), "--models", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err
    assert "cannot load" in err and "--train" in err and "wb_models.json" in err
    assert "good.csv: 2001 samples, 1 steady segment(s)" in err


def test_every_argument_has_help():
    for action in estimate._parser()._actions:
        assert action.help, action.dest
    text = " ".join(estimate._parser().format_help().split())
    assert "'measured' (default), n = -az/g" in text and "eq. (13)" in text


def test_error_messages_read_as_plain_numbers():
    messages = []
    for make in (lambda: data.WBSpec(altitudes_ft=(np.float64(45000.0),), mach_step=0.05,
                                     weights_lbf=(2e4,), xcgs=(0.3,)),
                 lambda: data.WBSpec(altitudes_ft=(0.0,), mach_step=0.05,
                                     weights_lbf=tuple(np.linspace(-1.0, 2e4, 2)), xcgs=(0.3,)),
                 lambda: SteadyDetector(window_s=np.float64(-0.5))):
        with pytest.raises(data.WBDataError) as info:
            make()
        messages.append(str(info.value))
    assert "altitude(s) [45000.0] ft outside" in messages[0]
    assert "got [-1.0, 20000.0]." in messages[1]
    assert messages[2].endswith("must be a positive number, got -0.5.")
    assert not any("np." in m for m in messages), messages
