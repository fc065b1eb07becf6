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


class _Stand_in:
    """Networks that predict a fixed weight and c.g. (no envelope to check)."""

    def predict(self, df):
        return np.full(len(df), 25000.0), np.full(len(df), 0.3)


@pytest.mark.parametrize("train", [False, True])
def test_networks_of_other_code_are_retrained_with_train(tmp_path, capsys, monkeypatch,
                                                         train):
    """Saved networks whose code fingerprint is not the running code's: --train retrains
    them (the folder is a cache keyed by the code), without --train they are used with a
    warning; networks of this code are loaded as they are."""
    import json

    from sysid.provenance import code_fingerprint

    good = _steady_csv(tmp_path / "good.csv")
    nets = tmp_path / "nets"
    nets.mkdir()
    calls = []
    monkeypatch.setattr(estimate, "_train",
                        lambda folder, seed, why="": calls.append(why) or _Stand_in())
    monkeypatch.setattr(models, "load_wb_models", lambda folder: _Stand_in())
    for fingerprint in ("0" * 16, code_fingerprint("weight_balance")):
        (nets / "wb_models.json").write_text(json.dumps({"code_fingerprint": fingerprint}))
        assert main([str(good), "--models", str(nets)] + (["--train"] if train else [])) == 0
        err = capsys.readouterr().err
        stale = fingerprint == "0" * 16
        assert ("saved by other weight-and-balance code" in err) == (stale and not train)
        if stale and train:
            assert len(calls) == 1 and "code fingerprint 0000000000000000, now " in calls[0]
        if stale and not train:
            assert "warning:" in err and "--train retrains them" in err
    assert len(calls) == (1 if train else 0)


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


def _steady_parquet(path, **changes):
    """The steady record of :func:`_steady_csv` as a plain Parquet file (pandas, without
    the project's metadata)."""
    csv = _steady_csv(path.with_suffix(".csv"), **changes)
    pd.read_csv(csv).to_parquet(path)
    csv.unlink()
    return path


def test_a_plain_parquet_log_is_read_as_a_csv_log(tmp_path, capsys, no_training):
    plain = _steady_parquet(tmp_path / "plain.parquet")
    log = estimate.read_any_log(plain)
    csv = estimate.read_any_log(_steady_csv(tmp_path / "same.csv"))
    assert log.meta == {"test_point": "plain"} and list(log.data.columns) == list(csv.data.columns)
    for c in csv.data.columns:
        np.testing.assert_array_equal(log.data[c].to_numpy(), csv.data[c].to_numpy())
    # it passes the checks and reaches the networks, as a CSV log does
    assert main([str(plain), "--models", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err
    assert "plain.parquet: a plain table without the project's metadata" in err
    assert "plain.parquet: 2001 samples, 1 steady segment(s)" in err
    assert "cannot load weight-and-balance networks" in err
    assert "f16_sysid_meta" not in err


def test_a_plain_parquet_log_names_what_is_missing(tmp_path, capsys, no_training):
    bad = _steady_parquet(tmp_path / "no_q.parquet", q_rps=None, elevator_deg=None)
    assert main([str(bad), "--models", str(tmp_path / "nets"), "--train"]) == 2
    err = capsys.readouterr().err
    assert "no_q.parquet" in err and "lacks the column(s) ['q_rps', 'elevator_deg']" in err
    assert "q_rps (pitch rate, rad/s)" in err and "az_fps2 (specific force" in err
    # --compat: the accelerometer position comes from --accel-pos, as for a CSV log
    good = _steady_parquet(tmp_path / "good.parquet", vt_fps=620.0, beta_rad=0.0,
                           psi_rad=0.0, ax_fps2=0.0, ay_fps2=0.0)
    assert main([str(good), "--models", str(tmp_path / "nets"), "--train", "--compat"]) == 2
    err = capsys.readouterr().err
    assert "good.parquet: --compat needs the accelerometer position" in err
    assert "CSV and plain Parquet logs carry no metadata" in err and "--accel-pos X Y Z" in err
    assert not (tmp_path / "nets").exists()


def test_an_unreadable_parquet_file_is_a_clear_error(tmp_path, capsys, no_training):
    broken = tmp_path / "broken.parquet"
    broken.write_bytes(b"not parquet")
    assert main([str(broken), "--models", str(tmp_path / "nets")]) == 2
    assert "cannot read Parquet file" in capsys.readouterr().err
    assert main([str(tmp_path / "absent.parquet"), "--models", str(tmp_path / "nets")]) == 2
    assert "no such Parquet file" in capsys.readouterr().err


def test_the_log_help_lists_the_channels_with_units():
    text = " ".join(estimate._parser().format_help().split())
    for c in ESTIMATOR_COLUMNS:
        assert f"{c} (" in text, c
    for unit in ("time since the start of the record, s", "angle of attack, rad",
                 "pressure altitude, ft", "dynamic pressure, lbf/ft^2", "pitch rate, rad/s",
                 "ft/s^2", "elevator deflection, deg"):
        assert unit in text, unit
    assert "plain Parquet" in text and "--accel-pos" in text
