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
