"""Tests of :mod:`sysid.compare.diagnosis`: envelope-coverage distances and figures.

Everything runs on a hand-made modelling data set: six training short-period manoeuvres
on a grid of Mach and altitude, each an ellipse in (alpha, elevator) around its own trim
alpha, and two validation manoeuvres, one between the training trims and one at a new
Mach (0.35 at 30,000 ft) with alpha 14-21 deg, beyond the training range. The distances
are checked against a brute-force NumPy computation of the same definition.
"""

import math

import numpy as np
import pandas as pd
import pytest

from sysid.compare.diagnosis import (
    REFERENCE_KEY,
    DiagnosisError,
    coverage_distances,
    distance_table,
    explain_point,
    plot_coverage,
)
from sysid.errors import SysidError
from sysid.identification.features import LONGITUDINAL_FS1, FeatureError, FeatureSet

WITH_MACH = FeatureSet("with_mach", ("alpha", "elevator", "mach", "lef"))
NO_MACH = FeatureSet("no_mach", ("alpha", "elevator"))
#: columns of WITH_MACH / NO_MACH for the brute force (lef is constant: dropped).
COLUMNS = {"with_mach": ("alpha_rad", "elevator_deg", "mach"),
           "no_mach": ("alpha_rad", "elevator_deg")}

TRAIN_GRID = [(0.4, 10000.0), (0.4, 20000.0), (0.5, 10000.0), (0.5, 20000.0),
              (0.6, 10000.0), (0.6, 20000.0)]
TRAIN_ALPHA0 = [2.0, 3.2, 4.4, 5.6, 6.8, 8.0]      # deg, one per training manoeuvre


def _manoeuvre(name, role, mach, alt_ft, alpha0_deg, amp_deg=1.5, n=200,
               manoeuvre="short_period"):
    t = np.arange(n) * (2 * np.pi / n)
    alpha = np.radians(alpha0_deg + amp_deg * np.sin(t))
    return pd.DataFrame({
        "test_point": name, "manoeuvre": manoeuvre, "role": role,
        "region": "linear" if alpha0_deg < 10 else "nonlinear",
        "t_s": t, "alpha_rad": alpha, "beta_rad": 0.0,
        "elevator_deg": -0.4 * alpha0_deg + 2.0 * np.cos(t), "aileron_deg": 0.0,
        "rudder_deg": 0.0, "lef_deg": 0.0,
        "mach": mach * (1 + 0.01 * np.sin(2 * t)), "alt_ft": alt_ft + 50.0 * np.sin(t),
        "vt_fps": mach * 1000.0, "q_rps": 0.1 * np.cos(t), "cm_ref": -0.5 * alpha})


def _data(n=200, outside_alpha0=17.5, with_inside=True):
    parts = [_manoeuvre(f"sp_train_{k}", "train", m, h, a, n=n)
             for k, ((m, h), a) in enumerate(zip(TRAIN_GRID, TRAIN_ALPHA0))]
    if with_inside:
        parts.append(_manoeuvre("sp_inside", "validation", 0.5, 15000.0, 5.0, n=n))
    parts.append(_manoeuvre("sp_outside", "validation", 0.35, 30000.0, outside_alpha0,
                            amp_deg=3.5, n=n))
    return pd.concat(parts, ignore_index=True)


def _brute(data, name, max_reference=None, max_query=None):
    """The documented definition, by full distance matrices (strides as documented)."""
    sp = data[data["manoeuvre"] == "short_period"]
    train, val = sp[sp["role"] == "train"], sp[sp["role"] == "validation"]
    cols = list(COLUMNS[name])
    xt, xv = train[cols].to_numpy(float), val[cols].to_numpy(float)
    mu, sd = xt.mean(axis=0), xt.std(axis=0)
    zt, zv = (xt - mu) / sd, (xv - mu) / sd

    def nearest(q, ref, shares=False):
        if max_reference is not None:
            ref = ref[::math.ceil(len(ref) / max_reference)]
        if max_query is not None:
            q = q[::math.ceil(len(q) / max_query)]
        d2 = ((q[:, None, :] - ref[None, :, :]) ** 2).sum(axis=2)
        if shares:
            sq = (q - ref[d2.argmin(axis=1)]) ** 2
            return dict(zip(cols, sq.mean(axis=0) / sq.sum(axis=1).mean()))
        return np.sqrt(d2).min(axis=1)

    def stats(d):
        return np.array([np.median(d), np.percentile(d, 90), d.max()])

    vtp, ttp = val["test_point"].to_numpy(), train["test_point"].to_numpy()
    points = {tp: stats(nearest(zv[vtp == tp], zt)) for tp in dict.fromkeys(vtp)}
    _brute.shares = {tp: nearest(zv[vtp == tp], zt, shares=True) for tp in dict.fromkeys(vtp)}
    per = np.array([stats(nearest(zt[ttp == tp], zt[ttp != tp]))
                    for tp in dict.fromkeys(ttp)])
    ref = np.array([np.median(per[:, 0]), np.median(per[:, 1]), per[:, 2].max(),
                    per[:, 0].max()])
    return points, ref


def _as_array(s, keys=("median", "p90", "max")):
    return np.array([s[k] for k in keys])


# --------------------------------------------------------------------- distances


def test_outside_point_is_far_and_inside_point_at_the_reference_scale():
    dist = coverage_distances(_data(), "Cm", [WITH_MACH, NO_MACH])
    assert list(dist) == ["with_mach", "no_mach", REFERENCE_KEY]
    assert list(dist["with_mach"]) == ["sp_inside", "sp_outside"]
    ref = dist[REFERENCE_KEY]
    for name in ("with_mach", "no_mach"):
        assert ref[name]["median"] > 0
        assert ref[name]["median"] <= ref[name]["p90"] <= ref[name]["max"]
        assert ref[name]["median"] <= ref[name]["worst_median"] <= ref[name]["max"]
    # new Mach and alpha beyond the training range: far outside the training data
    out_ratio = dist["with_mach"]["sp_outside"]["median"] / ref["with_mach"]["median"]
    assert out_ratio > 5.0, out_ratio
    # between the training trims, no Mach in the set: the training manoeuvres' own scale
    in_ratio = dist["no_mach"]["sp_inside"]["median"] / ref["no_mach"]["median"]
    assert 0.3 < in_ratio < 3.0, in_ratio
    assert dist["no_mach"]["sp_outside"]["median"] > 10.0 * ref["no_mach"]["median"]
    assert all(isinstance(v, float) for fs in dist.values() for s in fs.values()
               for k, v in s.items() if k != "shares")
    # its alpha beyond the training range and its new Mach put the outside point
    # outside (measured: alpha 54 %, mach 34 %, elevator 11 %); the shares sum to 1
    shares = dist["with_mach"]["sp_outside"]["shares"]
    assert list(shares)[:2] == ["alpha", "mach"], shares
    np.testing.assert_allclose(sum(shares.values()), 1.0, rtol=1e-12)


def test_distances_match_a_brute_force_computation():
    data = _data(n=30)
    dist = coverage_distances(data, "Cm", [WITH_MACH, NO_MACH])
    for name in ("with_mach", "no_mach"):
        points, ref = _brute(data, name)
        for tp, expected in points.items():
            np.testing.assert_allclose(_as_array(dist[name][tp]), expected, rtol=1e-12)
            got = dist[name][tp]["shares"]
            want = {e: _brute.shares[tp][c] for e, c in zip(("alpha", "elevator", "mach"),
                                                            COLUMNS[name])}
            assert set(got) == set(want)
            np.testing.assert_allclose([got[k] for k in want], list(want.values()),
                                       rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(
            _as_array(dist[REFERENCE_KEY][name], ("median", "p90", "max", "worst_median")),
            ref, rtol=1e-12)


def test_strided_subsampling_matches_the_documented_strides():
    data = _data(n=30)
    dist = coverage_distances(data, "Cm", NO_MACH, max_reference=40, max_query=7)
    points, ref = _brute(data, "no_mach", max_reference=40, max_query=7)
    for tp, expected in points.items():
        np.testing.assert_allclose(_as_array(dist["no_mach"][tp]), expected, rtol=1e-12)
    np.testing.assert_allclose(
        _as_array(dist[REFERENCE_KEY]["no_mach"], ("median", "p90", "max", "worst_median")),
        ref, rtol=1e-12)
    full = coverage_distances(data, "Cm", NO_MACH)
    assert full[REFERENCE_KEY]["no_mach"] != dist[REFERENCE_KEY]["no_mach"]


def test_training_rows_alone_define_the_standardisation():
    base = coverage_distances(_data(), "Cm", [WITH_MACH, NO_MACH])
    moved = _data(outside_alpha0=30.0, with_inside=False)
    lateral = _manoeuvre("dr_val", "validation", 0.9, 40000.0, 25.0, manoeuvre="dutch_roll")
    other = coverage_distances(pd.concat([moved, lateral], ignore_index=True), "Cm",
                               [WITH_MACH, NO_MACH])
    assert other[REFERENCE_KEY] == base[REFERENCE_KEY]
    assert list(other["no_mach"]) == ["sp_outside"]
    assert (other["no_mach"]["sp_outside"]["median"]
            > base["no_mach"]["sp_outside"]["median"] + 1.0)
    # a changed training manoeuvre does change the reference (the check above can fail)
    train = _data()
    train.loc[train["test_point"] == "sp_train_0", "alpha_rad"] -= np.radians(1.0)
    changed = coverage_distances(train, "Cm", NO_MACH)
    assert changed[REFERENCE_KEY]["no_mach"] != base[REFERENCE_KEY]["no_mach"]


def test_feature_sets_by_name_or_object():
    data = _data(n=40)
    by_name = coverage_distances(data, "Cm", "long_fs1")
    assert by_name == coverage_distances(data, "Cm", [LONGITUDINAL_FS1])
    assert list(by_name) == ["long_fs1", REFERENCE_KEY]
    assert np.isfinite(_as_array(by_name["long_fs1"]["sp_outside"])).all()


# ------------------------------------------------------------------------ errors


def test_bad_coefficient_is_a_clear_diagnosis_error():
    with pytest.raises(DiagnosisError, match=r"unknown coefficient 'CQ'; valid: \['CD'"):
        coverage_distances(_data(n=20), "CQ", NO_MACH)
    assert issubclass(DiagnosisError, SysidError) and issubclass(DiagnosisError, ValueError)


def test_other_bad_inputs():
    data = _data(n=20)
    with pytest.raises(DiagnosisError, match=r"\['role'\]"):
        coverage_distances(data.drop(columns="role"), "Cm", NO_MACH)
    with pytest.raises(FeatureError, match="elevator_deg"):
        coverage_distances(data.drop(columns="elevator_deg"), "Cm", NO_MACH)
    with pytest.raises(DiagnosisError, match="two training manoeuvres"):
        coverage_distances(data[data["test_point"].isin(["sp_train_0", "sp_inside"])],
                           "Cm", NO_MACH)
    with pytest.raises(DiagnosisError, match="no training or|lateral|bank_to_bank"):
        coverage_distances(data, "Cl", NO_MACH)
    with pytest.raises(DiagnosisError, match="constant"):
        coverage_distances(data, "Cm", FeatureSet("flat", ("lef", "beta")))
    with pytest.raises(DiagnosisError, match="unique"):
        coverage_distances(data, "Cm", [NO_MACH, NO_MACH])
    with pytest.raises(DiagnosisError, match="max_query"):
        coverage_distances(data, "Cm", NO_MACH, max_query=0)
    bad = data.copy()
    bad.loc[0, "alpha_rad"] = np.nan
    with pytest.raises(DiagnosisError, match="non-finite"):
        coverage_distances(bad, "Cm", NO_MACH)


# ----------------------------------------------------------------- table, words


def test_distance_table_rows():
    dist = coverage_distances(_data(n=30), "Cm", [WITH_MACH, NO_MACH])
    rows = distance_table(dist)
    assert [r[:2] for r in rows] == [["with_mach", "sp_inside"], ["with_mach", "sp_outside"],
                                     ["no_mach", "sp_inside"], ["no_mach", "sp_outside"]]
    for fs, tp, med, p90, ref in rows:
        assert all(type(v) is float for v in (med, p90, ref))
        np.testing.assert_allclose([med, p90, ref], [dist[fs][tp]["median"],
                                                     dist[fs][tp]["p90"],
                                                     dist[REFERENCE_KEY][fs]["median"]],
                                   rtol=0)
    with pytest.raises(DiagnosisError, match="coverage_distances"):
        distance_table({"no_mach": {}})


def _hand_distances(ref_a, ref_b):
    return {"A": {"p": {"median": 2.0, "p90": 3.0, "max": 4.0}},
            "B": {"p": {"median": 0.5, "p90": 0.6, "max": 0.7}},
            REFERENCE_KEY: {"A": {"median": ref_a, "p90": 1.0, "max": 1.0},
                            "B": {"median": ref_b, "p90": 1.0, "max": 1.0}}}


def test_explain_point_states_the_numbers():
    errors = {"A": {"p": 1e-4}, "B": {"p": 2e-4}}
    lines = explain_point(_hand_distances(0.5, 0.25), errors, "p")
    assert len(lines) == 4
    assert lines[0].startswith("A: p's median distance") and "4 times" in lines[0]
    assert "(0.5)" in lines[0] and "MSE 0.0001" in lines[0]
    assert lines[1].startswith("B:") and "2 times" in lines[1] and "MSE 0.0002" in lines[1]
    assert lines[2] == ("A places p farthest outside the training data (ratio 4); "
                        "B nearest (ratio 2).")
    assert lines[3].startswith("The largest MSE on p is B's (0.0002), while A places")
    # other numbers, other comparison: nothing is hard-coded
    lines = explain_point(_hand_distances(4.0, 0.05), {"A": {"p": 1e-4}}, "p")
    assert lines[2] == ("B places p farthest outside the training data (ratio 10); "
                        "A nearest (ratio 0.5).")
    assert "no MSE given" in lines[1] and len(lines) == 3
    with pytest.raises(DiagnosisError, match=r"unknown validation point 'q'; valid: \['p'\]"):
        explain_point(_hand_distances(1.0, 1.0), errors, "q")


def test_the_largest_mse_is_called_only_beyond_the_seed_spread():
    errors = {"A": {"p": 1e-4}, "B": {"p": 2e-4}}
    one = explain_point(_hand_distances(0.5, 0.25), errors, "p")[3]
    assert one.endswith("With one seed the spread is unknown, so no difference in MSE "
                        "is called.")
    tight = {"A": {"p": 1e-5}, "B": {"p": 1e-5}}
    called = explain_point(_hand_distances(0.5, 0.25), errors, "p", tight, 3)[3]
    assert called.endswith("Over 3 seeds it is larger beyond the spread than every "
                           "other set's.")
    wide = {"A": {"p": 6e-5}, "B": {"p": 6e-5}}
    tied = explain_point(_hand_distances(0.5, 0.25), errors, "p", wide, 3)[3]
    assert tied.endswith("Over 3 seeds it is within the spread of A, so no feature set "
                         "is called the worst on p.")


def test_diagnose_run_explains_the_label_ratio_it_prints():
    from types import SimpleNamespace

    from sysid.compare.diagnosis import diagnose_run

    data = _data(n=30)
    specs = [SimpleNamespace(kind="features", coefficient="Cm", feature_set=fs.name,
                             features=fs.to_dict()) for fs in (WITH_MACH, NO_MACH)]

    def entry(inside, outside):
        pm = {"sp_inside": {"mse": inside}, "sp_outside": {"mse": outside}}
        return {"overall": {"mse": inside + outside}, "per_manoeuvre": pm,
                "per_manoeuvre_sd": {tp: {"mse": 0.1 * m["mse"]} for tp, m in pm.items()},
                "seeds": [0, 1, 2]}

    results = {"features": {"Cm": {"with_mach": entry(1e-5, 3e-3),
                                   "no_mach": entry(2e-5, 1e-3)}}}
    d = diagnose_run(data, results, specs)["Cm"]
    assert d["best_feature_set"] == "no_mach" and d["worst_point"] == "sp_outside"
    (label,) = [x for x in d["explanation"] if "nearly constant" in x]
    ratio = d["labels"]["with_mach"]["mach"]
    assert label.startswith(f"with_mach: mach ({ratio:.2g}) is nearly constant within "
                            "every training manoeuvre (in brackets: its within-manoeuvre "
                            "s.d. over its between-manoeuvre s.d.)")
    assert any(x.endswith("larger beyond the spread than every other set's.")
               for x in d["explanation"])


def test_explain_point_on_computed_distances():
    dist = coverage_distances(_data(n=40), "Cm", [WITH_MACH, NO_MACH])
    ratios = {n: dist[n]["sp_outside"]["median"] / dist[REFERENCE_KEY][n]["median"]
              for n in ("with_mach", "no_mach")}
    far = max(ratios, key=ratios.get)
    errors = {"with_mach": {"sp_outside": 3e-3}, "no_mach": {"sp_outside": 1e-3}}
    lines = explain_point(dist, errors, "sp_outside")
    assert lines[2].startswith(f"{far} places sp_outside farthest")
    assert f"{ratios[far]:.3g}" in lines[2]


# ----------------------------------------------------------------------- figures


def test_plot_coverage_writes_pngs_and_skips_a_missing_group(tmp_path):
    data = _data()
    figs = plot_coverage(data, tmp_path / "figs", max_train_points=100)
    assert [f[0] for f in figs] == ["longitudinal"]
    name, path, caption = figs[0]
    assert path == tmp_path / "figs" / "coverage_longitudinal.png"
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 5000
    assert "6 short_period manoeuvres, 1 in 12 of 1200 samples" in caption
    assert "2 validation manoeuvres" in caption
    assert not (tmp_path / "figs" / "coverage_lateral.png").exists()
    lateral = pd.concat([_manoeuvre("bb_train", "train", 0.5, 10000.0, 4.0, n=50,
                                    manoeuvre="bank_to_bank"),
                         _manoeuvre("dr_val", "validation", 0.6, 20000.0, 6.0, n=50,
                                    manoeuvre="dutch_roll")], ignore_index=True)
    figs = plot_coverage(pd.concat([data, lateral], ignore_index=True), tmp_path)
    assert [f[0] for f in figs] == ["longitudinal", "lateral"]
    assert (tmp_path / "coverage_lateral.png").stat().st_size > 5000
    assert ("1 bank_to_bank/dutch_roll manoeuvre, all 50 samples); 1 validation manoeuvre "
            "in colour." in figs[1][2])
    assert plot_coverage(lateral.assign(manoeuvre="other"), tmp_path / "none") == []
    with pytest.raises(DiagnosisError, match="alt_ft"):
        plot_coverage(data.drop(columns="alt_ft"), tmp_path)


def test_inputs_constant_within_manoeuvres_are_found_as_labels():
    """Mach nearly constant within each synthetic manoeuvre and different between them
    is a label (measured ratio 0.044); alpha and elevator vary within them: not labels."""
    from sysid.compare.diagnosis import label_inputs

    data = _data(n=30)
    lab = label_inputs(data, "Cm", WITH_MACH)
    assert list(lab) == ["mach"] and 0.0 < lab["mach"] < 0.06
    assert label_inputs(data, "Cm", NO_MACH) == {}
    moving = data.copy()
    moving["mach"] = moving["mach"] + 0.05 * np.sin(np.arange(len(moving)))
    assert "mach" not in label_inputs(moving, "Cm", WITH_MACH)
    with pytest.raises(DiagnosisError, match="unknown coefficient"):
        label_inputs(data, "CX", WITH_MACH)
