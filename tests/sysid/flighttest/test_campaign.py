"""Campaign definitions: the thesis preset, TOML round trip, bad definitions."""

import pytest

from sysid.errors import CampaignError
from sysid.flighttest.campaign import (
    THESIS_VALIDATION,
    Campaign,
    TestPoint,
    campaign_to_toml,
    classify_region,
    load_campaign,
    preset,
    thesis_campaign,
)


def test_thesis_counts_and_validation_points():
    c = thesis_campaign()
    assert c.counts() == {"short_period": {"train": 22, "validation": 4},
                          "bank_to_bank": {"train": 49, "validation": 4},
                          "dutch_roll": {"train": 45, "validation": 4}}
    for man in ("short_period", "bank_to_bank", "dutch_roll"):
        val = {(p.mach, p.alt_ft) for p in c.select(man, "validation")}
        assert val == set(THESIS_VALIDATION)
        # validation conditions are not flown for training
        assert not val & {(p.mach, p.alt_ft) for p in c.select(man, "train")}
    assert {p.target for p in c.select("bank_to_bank")} == {30.0, 60.0}
    assert {p.target for p in c.select("dutch_roll")} == {5.0, 10.0}


def test_thesis_envelope_shape():
    c = thesis_campaign()
    sp = c.select("short_period")
    assert {p.alt_ft for p in sp} == {10000.0, 20000.0, 30000.0}
    assert min(p.mach for p in c.points) == 0.3 and max(p.mach for p in c.points) == 0.8
    per_alt = {h: sum(p.alt_ft == h for p in sp) for h in (10000.0, 20000.0, 30000.0)}
    assert per_alt[20000.0] < per_alt[10000.0] < per_alt[30000.0]     # sparse middle
    for p in c.points:
        assert p.region == classify_region(p.mach)
    assert classify_region(0.65) == "linear" and classify_region(0.35) == "nonlinear"
    assert classify_region(0.8) == "nonlinear" and classify_region(0.5) == "linear"


def test_thesis_envelope_cases():
    c = thesis_campaign()
    sizes = {k: len(v) for k, v in c.cases.items()}
    assert sizes == {"1_nonlinear_sparse": 4, "2_nonlinear_dense": 10, "3_linear_sparse": 4,
                     "4_linear_dense": 11, "5_full_sparse": 8, "6_full_dense": 22}
    for name, members in c.cases.items():
        pts = [c.point(m) for m in members]
        assert all(p.manoeuvre == "short_period" and p.role == "train" for p in pts)
        if "nonlinear" in name:
            assert {p.region for p in pts} == {"nonlinear"}
        elif "linear" in name:
            assert {p.region for p in pts} == {"linear"}
    assert set(c.cases["5_full_sparse"]) == set(c.cases["1_nonlinear_sparse"]) | set(
        c.cases["3_linear_sparse"])


def test_toml_round_trip(tmp_path):
    c = thesis_campaign()
    f = tmp_path / "thesis.toml"
    f.write_text(campaign_to_toml(c))
    assert load_campaign(f) == c
    assert preset("quick").name == "quick"


def test_bad_definitions(tmp_path):
    with pytest.raises(CampaignError, match="manoeuvre"):
        TestPoint("x", "loop", 0.5, 1e4, 4.0, "linear", "train")
    with pytest.raises(CampaignError, match="role"):
        TestPoint("x", "short_period", 0.5, 1e4, 4.0, "linear", "test")
    p = TestPoint("x", "short_period", 0.5, 1e4, 4.0, "linear", "train")
    with pytest.raises(CampaignError, match="duplicate"):
        Campaign("c", (p, p))
    with pytest.raises(CampaignError, match="empty"):
        Campaign("c", (p,), cases={"none": ()})
    with pytest.raises(CampaignError, match="unknown test points"):
        Campaign("c", (p,), cases={"c1": ("y",)})
    with pytest.raises(CampaignError, match="no test points"):
        Campaign("c", ())
    with pytest.raises(CampaignError, match="preset"):
        preset("huge")
    bad = tmp_path / "bad.toml"
    bad.write_text("[[points]]\nname = 'a'\n")
    with pytest.raises(CampaignError, match="bad.toml"):
        load_campaign(bad)


def _quick_file(tmp_path, name, edit):
    """The quick campaign as a TOML file, with ``edit(text)`` applied."""
    f = tmp_path / f"{name}.toml"
    f.write_text(edit(campaign_to_toml(preset("quick"))))
    return f


def test_a_quoted_number_names_the_point_key_value_and_what_is_expected(tmp_path):
    f = _quick_file(tmp_path, "quoted", lambda t: t.replace("mach = 0.5\n", 'mach = "0.5"\n', 1))
    with pytest.raises(CampaignError) as info:
        load_campaign(f)
    msg = str(info.value)
    assert "quoted.toml" in msg and "[[points]] #1 ('sp_m0.500_h20k_t4')" in msg
    assert "mach = '0.5' (str): expected a finite number (the Mach number, in (0.05, 1.2))" in msg
    assert "write numbers without quotes: mach = 0.5" in msg
    assert "not supported" not in msg


def test_an_unknown_key_lists_the_valid_keys(tmp_path):
    f = _quick_file(tmp_path, "extra", lambda t: t.replace('role = "validation"\n',
                                                           'role = "validation"\nfoo = 1\n', 1))
    with pytest.raises(CampaignError) as info:
        load_campaign(f)
    msg = str(info.value)
    assert "[[points]] #2 ('sp_m0.650_h30k_t4'): unknown key 'foo' = 1; valid keys: name, " \
           "manoeuvre, mach, alt_ft, target, region, role, amplitude, pulse_width_s" in msg
    assert "__init__" not in msg and "keyword argument" not in msg
    f = _quick_file(tmp_path, "setting", lambda t: t.replace("[campaign]\n", "[campaign]\nrate = 2\n"))
    with pytest.raises(CampaignError, match=r"\[campaign\]: unknown key 'rate' = 2; valid keys: "
                                            "name, hold_s, record_s, log_rate_hz, substeps"):
        load_campaign(f)
    f = _quick_file(tmp_path, "table", lambda t: t + "\n[extras]\nx = 1\n")
    with pytest.raises(CampaignError, match="unknown table 'extras'; valid tables"):
        load_campaign(f)


def test_every_problem_of_a_file_is_listed(tmp_path):
    def edit(t):
        t = t.replace("substeps = 2", "substeps = 2.5")
        t = t.replace("alt_ft = 30000.0", "alt_ft = true", 1)           # point 2
        return t.replace("target = 30.0", "target = -1.0", 1)            # point 3
    with pytest.raises(CampaignError) as info:
        load_campaign(_quick_file(tmp_path, "many", edit))
    msg = str(info.value)
    assert "has 3 problems" in msg
    assert "[campaign]: substeps = 2.5 (float): expected an integer" in msg
    assert "[[points]] #2 ('sp_m0.650_h30k_t4'): alt_ft = True (bool): expected a finite " \
           "number (the altitude in ft, in [0, 50000])" in msg
    assert "[[points]] #3 ('btb_m0.500_h20k_t30'): target = -1.0: expected the response " \
           "target in deg, positive" in msg


@pytest.mark.parametrize("edit, expected", [
    (lambda t: t.replace('manoeuvre = "short_period"', 'manoeuvre = "loop"', 1),
     "manoeuvre = 'loop': expected one of short_period, bank_to_bank, dutch_roll"),
    (lambda t: t.replace("pulse_width_s = 0.4", "pulse_width_s = nan", 1),
     "pulse_width_s = nan (float): expected a finite number"),
    (lambda t: t.replace('name = "sp_m0.500_h20k_t4"', "name = 3", 1),
     "[[points]] #1: name = 3 (int): expected a string"),
    (lambda t: t.replace('sp_train = [', 'sp_train = "x"\nold = ['),
     "[cases]: sp_train = 'x': expected a list of test-point names"),
    (lambda t: t.replace('name = "quick"\n', ""),
     "[campaign]: missing key(s) 'name'"),
    (lambda t: t.replace("record_s = 15.0", "record_s = 4.0"),
     "record_s = 4.0 s: expected more than hold_s = 5.0 s"),
])
def test_bad_values_are_named(tmp_path, edit, expected):
    with pytest.raises(CampaignError) as info:
        load_campaign(_quick_file(tmp_path, "bad", edit))
    assert expected in str(info.value) and "bad.toml" in str(info.value)


def test_test_points_check_their_types_in_python_too():
    with pytest.raises(CampaignError, match=r"test point 'x': mach = '0\.5' \(str\)"):
        TestPoint("x", "short_period", "0.5", 1e4, 4.0, "linear", "train")
    with pytest.raises(CampaignError, match="substeps = 0: expected a positive integer"):
        Campaign("c", (TestPoint("x", "short_period", 0.5, 1e4, 4.0, "linear", "train"),),
                 substeps=0)
