"""Flight-test campaigns: test points over the Mach/altitude envelope, as data.

A :class:`Campaign` is a frozen list of :class:`TestPoint` s plus the record settings.
Presets: :func:`thesis_campaign` (the MSc thesis, chapter 2) and
:func:`quick_campaign` (a handful of manoeuvres for tests and demos). Campaigns load
from TOML (:func:`load_campaign`) so that experiments are data, not code.

Envelope regions
----------------
Following the thesis (section 2.2.2: "between 0.4 Mach and 0.6-0.7 Mach is considered
the linear flight region"), a point is **linear** when ``0.4 <= Mach <= 0.7`` and
**nonlinear** otherwise: below Mach 0.4 the trim alpha approaches the stall region
(alpha 10-20 deg at 30,000 ft), above Mach 0.7 the dynamic pressure, elevator and flap
deflections are large. (This plant's tables do not depend on Mach, so "transonic" here
means high dynamic pressure, not compressibility.) :func:`classify_region` is the rule.
"""

import math
import numbers
import tomllib
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from ..errors import CampaignError, plain

__all__ = [
    "MANOEUVRE_TYPES", "REGIONS", "ROLES", "TestPoint", "Campaign", "classify_region",
    "thesis_campaign", "reduced_campaign", "quick_campaign", "load_campaign",
    "campaign_to_toml", "preset", "REQUIREMENTS", "REDUCED_TRAIN", "REDUCED_VALIDATION",
    "POINT_KEYS", "POINT_REQUIRED", "CAMPAIGN_KEYS", "FILE_TABLES", "PLANT_KEYS",
    "AERO_EFFECTS",
]

#: Manoeuvre type -> (excited control, input shape, measured response).
MANOEUVRE_TYPES = {
    "short_period": ("elevator_deg", "3211", "alpha"),
    "bank_to_bank": ("aileron_deg", "121", "phi"),
    "dutch_roll": ("rudder_deg", "121", "beta"),
}
REGIONS = ("linear", "nonlinear")
ROLES = ("train", "validation")

#: Table 2.1 of the thesis. short period: peak alpha excursion from trim, desired within
#: [3, 5] deg (the thesis excites "+/-3 to 5 deg"), acceptable up to 8 deg; bank to bank
#: and Dutch roll: peak bank / sideslip within a 20 % band of the target.
REQUIREMENTS = {
    "short_period": {"desired_deg": (3.0, 5.0), "acceptable_deg": (3.0, 8.0),
                     "aim_deg": 4.0},
    "bank_to_bank": {"band": 0.20},
    "dutch_roll": {"band": 0.20},
}

_DEFAULT_PULSE_S = {"short_period": 0.4, "bank_to_bank": 1.0, "dutch_roll": 0.75}

#: The keys of a ``[[points]]`` entry of a campaign file (the fields of
#: :class:`TestPoint`): key -> (kind, what is expected). Kinds: ``'string'``,
#: ``'number'`` (a finite TOML integer or float), ``'integer'``.
POINT_KEYS = {
    "name": ("string", "a unique name, e.g. 'sp_m0.50_h10k'"),
    "manoeuvre": ("string", f"one of {', '.join(MANOEUVRE_TYPES)}"),
    "mach": ("number", "the Mach number, in (0.05, 1.2)"),
    "alt_ft": ("number", "the altitude in ft, in [0, 50000]"),
    "target": ("number", "the response target in deg, positive"),
    "region": ("string", f"one of {', '.join(REGIONS)}; default: from the Mach number"),
    "role": ("string", f"one of {', '.join(ROLES)}"),
    "amplitude": ("number", "the input amplitude in deg; leave it out to size it "
                            "automatically"),
    "pulse_width_s": ("number", "the unit pulse width in s, positive; default: the "
                                "manoeuvre's"),
}
#: The keys every ``[[points]]`` entry must have.
POINT_REQUIRED = ("name", "manoeuvre", "mach", "alt_ft", "target", "role")
#: The keys of a campaign file's ``[campaign]`` table (the settings of :class:`Campaign`).
CAMPAIGN_KEYS = {
    "name": ("string", "the campaign's name"),
    "hold_s": ("number", "the trim hold in s, in [5, 10]"),
    "record_s": ("number", "the record length in s, longer than hold_s"),
    "log_rate_hz": ("number", "the log rate in Hz, positive"),
    "substeps": ("integer", "the RK4 steps per logged sample, a positive integer"),
    "plant": ("string", "the plant: 'f16' (the built-in F-16, the default) or "
                        "'jsbsim:<aircraft>' (a JSBSim model, e.g. 'jsbsim:c172p')"),
    "latitude_deg": ("number", "a JSBSim plant's geodetic latitude in deg, in [-90, 90]"),
    "longitude_deg": ("number", "a JSBSim plant's longitude in deg"),
    "heading_deg": ("number", "a JSBSim plant's true heading at each start, in deg"),
    "input_lag_s": ("number", "a JSBSim plant's input shaping, the time constant in s of "
                              "two first-order lags on each command, in [0, 1]"),
    "fcs": ("string", "a JSBSim plant's flight control system: 'kept' (the default) or "
                      "'bypassed'"),
    "aero_effects": ("string list", "the aircraft's aerodynamic effects that the feature "
                                    "sets model beyond the F-16's: 'propwash' (a "
                                    "propeller's slipstream over the tail)"),
    "fcs_bypass": ("string table", "with fcs = 'bypassed', the FCS components to bypass, "
                                   "each = the control whose command it reads ('elevator', "
                                   "'aileron' or 'rudder') or 'off' (disconnected); "
                                   "default those writing the standard surface positions"),
}
#: The plant settings of a campaign, kept out of its TOML when they are the defaults (the
#: built-in F-16), so that an F-16 campaign's text, and every cache key made from it,
#: stays what it was.
PLANT_KEYS = ("plant", "latitude_deg", "longitude_deg", "heading_deg", "input_lag_s", "fcs",
              "fcs_bypass", "aero_effects")
#: The aerodynamic effects a campaign may declare (the keys of
#: :data:`sysid.identification.features.EFFECT_TERMS`).
AERO_EFFECTS = ("propwash", "alphadot")
#: The top-level tables of a campaign file.
FILE_TABLES = ("campaign", "cases", "points")


def _kind_problem(key, value, kind, what):
    """``None`` when ``value`` is of ``kind``, else the sentence saying what is wrong."""
    if kind == "string":
        ok = isinstance(value, str)
    elif kind == "string list":
        ok = isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value)
    elif kind == "string table":
        ok = isinstance(value, dict) and all(isinstance(k, str) and isinstance(v, str)
                                             for k, v in value.items())
    elif kind == "integer":
        ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    else:
        ok = (isinstance(value, numbers.Real) and not isinstance(value, bool)
              and math.isfinite(value))
    if ok:
        return None
    hint = ""
    if kind != "string" and isinstance(value, str):
        try:
            float(value)
            hint = f" (in TOML, write numbers without quotes: {key} = {value})"
        except ValueError:
            pass
    elif kind == "string" and not isinstance(value, str):
        hint = f' (in TOML, quote strings: {key} = "{value}")'
    article = {"string": "a string", "number": "a finite number", "integer": "an integer",
               "string table": 'a table of strings (key = "value")',
               "string list": 'a list of strings (["a", "b"])'}
    return (f"{key} = {_shown(value)} ({type(value).__name__}): expected {article[kind]} "
            f"({what}){hint}")


def _field_problems(values, spec):
    """The type problems of the present, non-``None`` keys of ``values`` (a dict)."""
    return [p for key, (kind, what) in spec.items()
            if values.get(key) is not None
            and (p := _kind_problem(key, values[key], kind, what)) is not None]


def classify_region(mach):
    """'linear' for 0.4 <= Mach <= 0.7, else 'nonlinear' (thesis section 2.2.2)."""
    m = float(mach)
    return "linear" if 0.4 - 1e-9 <= m <= 0.7 + 1e-9 else "nonlinear"


@dataclass(frozen=True)
class TestPoint:
    """One manoeuvre of a campaign.

    Attributes
    ----------
    name : str
        Unique identifier, e.g. ``'sp_m0.50_h10k'``.
    manoeuvre : {'short_period', 'bank_to_bank', 'dutch_roll'}
    mach : float
    alt_ft : float
    target : float
        Response target: peak alpha excursion (deg) for the short period; target bank
        angle (deg) for bank to bank; target sideslip (deg) for the Dutch roll.
    amplitude : float or None
        Input amplitude (deg). ``None``: sized automatically to meet the target.
    pulse_width_s : float
        Unit pulse width of the 3-2-1-1 or 1-2-1.
    region : {'linear', 'nonlinear'}
    role : {'train', 'validation'}
    """

    __test__ = False   # not a pytest class

    name: str
    manoeuvre: str
    mach: float
    alt_ft: float
    target: float
    region: str
    role: str
    amplitude: float = None
    pulse_width_s: float = None

    def __post_init__(self):
        bad = _field_problems(asdict(self), POINT_KEYS)
        if bad:
            raise CampaignError(f"test point {self.name!r}: " + "; ".join(bad) + ".")
        checks = (("manoeuvre", self.manoeuvre in MANOEUVRE_TYPES),
                  ("region", self.region in REGIONS), ("role", self.role in ROLES),
                  ("mach", 0.05 < self.mach < 1.2), ("alt_ft", 0.0 <= self.alt_ft <= 50000.0),
                  ("pulse_width_s", self.pulse_width_s is None or self.pulse_width_s > 0),
                  ("target", self.target > 0))
        for key, ok in checks:
            if not ok:
                raise CampaignError(f"test point {self.name!r}: {key} = "
                                    f"{_shown(getattr(self, key))}: expected "
                                    f"{POINT_KEYS[key][1]}.")
        if self.pulse_width_s is None:
            object.__setattr__(self, "pulse_width_s", _DEFAULT_PULSE_S[self.manoeuvre])

    @property
    def control(self):
        return MANOEUVRE_TYPES[self.manoeuvre][0]


@dataclass(frozen=True)
class Campaign:
    """A flight-test campaign: test points and how each manoeuvre is recorded.

    Attributes
    ----------
    name : str
    points : tuple of TestPoint
    hold_s : float
        Trim hold before the input (thesis section 2.1.2: 5-10 s).
    record_s : float
        Length of every record (s), from the start of the trim hold.
    log_rate_hz : float
    substeps : int
        RK4 steps per logged sample.
    cases : dict of str -> tuple of str
        Named subsets of the training points (e.g. the envelope-coverage cases of the
        thesis, chapter 6), by test-point name.
    plant : str
        ``'f16'``, the built-in F-16 plant, or ``'jsbsim:<aircraft>'``
        (:mod:`sysid.flighttest.jsbsim_plant`; the inputs are then the aircraft's
        normalised pilot commands, and ``amplitude`` is in those units).
    latitude_deg, longitude_deg, heading_deg : float or None
        Where and which way a JSBSim plant starts each record (defaults: those of
        :class:`~sysid.flighttest.jsbsim_plant.JSBSimPlant`); not for the F-16.
    input_lag_s : float or None
        A JSBSim plant's input shaping (default: the plant's,
        :class:`~sysid.flighttest.jsbsim_plant.JSBSimPlant`); not for the F-16, whose
        actuators are in its model.
    fcs, fcs_bypass : str or None, dict or None
        A JSBSim plant's flight control system, ``'kept'`` (default) or ``'bypassed'``,
        and the components a bypass makes read the pilot's commands
        (``{component: control}``; :mod:`sysid.flighttest.jsbsim_fcs`).
    aero_effects : tuple of str or None
        The aircraft's aerodynamic effects beyond the F-16's (:data:`AERO_EFFECTS`),
        written into each log's ``meta['aero_effects']``: the feature sets gain their
        terms (:data:`sysid.identification.features.EFFECT_TERMS`).
    """

    name: str
    points: tuple
    hold_s: float = 5.0
    record_s: float = 20.0
    log_rate_hz: float = 100.0
    substeps: int = 2
    cases: dict = field(default_factory=dict)
    plant: str = "f16"
    latitude_deg: float = None
    longitude_deg: float = None
    heading_deg: float = None
    input_lag_s: float = None
    fcs: str = None
    fcs_bypass: dict = None
    aero_effects: tuple = None

    def __post_init__(self):
        bad = _field_problems({k: getattr(self, k) for k in CAMPAIGN_KEYS}, CAMPAIGN_KEYS)
        if bad:
            raise CampaignError(f"campaign {self.name!r}: " + "; ".join(bad) + ".")
        if self.substeps < 1:
            raise CampaignError(f"campaign {self.name!r}: substeps = {self.substeps}: "
                                "expected a positive integer (RK4 steps per logged sample).")
        if self.plant != "f16" and not (self.plant.startswith("jsbsim:")
                                        and len(self.plant) > len("jsbsim:")):
            raise CampaignError(f"campaign {self.name!r}: plant = {self.plant!r}: expected "
                                f"{CAMPAIGN_KEYS['plant'][1]}.")
        placed = [k for k in PLANT_KEYS[1:] if getattr(self, k) is not None]
        if self.plant == "f16" and placed:
            raise CampaignError(f"campaign {self.name!r}: {', '.join(placed)} are a JSBSim "
                                "plant's; the built-in F-16 flies a flat Earth, with its own actuators.")
        if self.latitude_deg is not None and not -90.0 <= self.latitude_deg <= 90.0:
            raise CampaignError(f"campaign {self.name!r}: latitude_deg = "
                                f"{_shown(self.latitude_deg)}: expected a latitude in [-90, 90].")
        if self.input_lag_s is not None and not 0.0 <= self.input_lag_s <= 1.0:
            raise CampaignError(f"campaign {self.name!r}: input_lag_s = "
                                f"{_shown(self.input_lag_s)}: expected a time constant in "
                                "[0, 1] s.")
        if self.fcs is not None and self.fcs not in ("kept", "bypassed"):
            raise CampaignError(f"campaign {self.name!r}: fcs = {_shown(self.fcs)}: "
                                f"expected {CAMPAIGN_KEYS['fcs'][1]}.")
        if self.fcs_bypass is not None and self.fcs != "bypassed":
            raise CampaignError(f"campaign {self.name!r}: fcs_bypass names the components "
                                "of a bypass; it needs fcs = \"bypassed\".")
        if self.fcs_bypass is not None:
            bad = {k: v for k, v in self.fcs_bypass.items()
                   if v not in ("elevator", "aileron", "rudder", "off")}
            if bad:
                raise CampaignError(f"campaign {self.name!r}: fcs_bypass {bad}: each "
                                    "component reads 'elevator', 'aileron' or 'rudder', "
                                    "or is disconnected, 'off'.")
        if self.aero_effects is not None:
            bad = sorted(set(self.aero_effects) - set(AERO_EFFECTS))
            if bad:
                raise CampaignError(f"campaign {self.name!r}: aero_effects {bad}: expected "
                                    f"some of {list(AERO_EFFECTS)}.")
            object.__setattr__(self, "aero_effects", tuple(self.aero_effects))
        object.__setattr__(self, "points", tuple(self.points))
        strays = [plain(p) for p in self.points if not isinstance(p, TestPoint)]
        if strays:
            raise CampaignError(f"campaign {self.name!r}: points must be TestPoint objects, "
                                f"got {strays}.")
        names = [p.name for p in self.points]
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise CampaignError(f"campaign {self.name!r}: duplicate test-point names {dup}.")
        if not self.points:
            raise CampaignError(f"campaign {self.name!r} has no test points.")
        if not (5.0 <= self.hold_s <= 10.0):
            raise CampaignError(f"hold_s = {self.hold_s} s: the thesis holds trim 5-10 s.")
        if self.log_rate_hz <= 0:
            raise CampaignError(f"campaign {self.name!r}: log_rate_hz = "
                                f"{_shown(self.log_rate_hz)}: expected a positive rate (Hz).")
        if self.record_s <= self.hold_s:
            raise CampaignError(f"campaign {self.name!r}: record_s = {_shown(self.record_s)} "
                                f"s: expected more than hold_s = {_shown(self.hold_s)} s.")
        for case, members in self.cases.items():
            unknown = sorted(set(members) - set(names))
            if unknown:
                raise CampaignError(f"case {case!r} names unknown test points {unknown}.")
            if not members:
                raise CampaignError(f"case {case!r} is empty.")
        object.__setattr__(self, "cases", {k: tuple(v) for k, v in self.cases.items()})

    def select(self, manoeuvre=None, role=None, region=None):
        """Test points filtered by manoeuvre type, role and region."""
        return tuple(p for p in self.points
                     if (manoeuvre is None or p.manoeuvre == manoeuvre)
                     and (role is None or p.role == role)
                     and (region is None or p.region == region))

    def counts(self):
        """{manoeuvre: {'train': n, 'validation': n}}."""
        out = {}
        for m in MANOEUVRE_TYPES:
            out[m] = {r: len(self.select(m, r)) for r in ROLES}
        return out

    def point(self, name):
        for p in self.points:
            if p.name == name:
                return p
        raise CampaignError(f"campaign {self.name!r} has no test point {name!r}.")

    def replace(self, **changes):
        return replace(self, **changes)


def _pt(man, mach, alt_ft, target, role="train"):
    tag = {"short_period": "sp", "bank_to_bank": "btb", "dutch_roll": "dr"}[man]
    name = f"{tag}_m{mach:.3f}_h{alt_ft / 1000:.0f}k_t{target:g}"
    return TestPoint(name, man, float(mach), float(alt_ft), float(target),
                     classify_region(mach), role)


#: The thesis' four validation conditions (Mach, altitude ft), all manoeuvre types.
THESIS_VALIDATION = ((0.65, 30000.0), (0.35, 30000.0), (0.80, 10000.0), (0.50, 10000.0))


def thesis_campaign():
    """The thesis' campaign (chapter 2): 26 short-period, 53 bank-to-bank, 49 Dutch-roll.

    Mach 0.3-0.8 at 10,000 / 20,000 / 30,000 ft; the linear middle at 20,000 ft is
    sparse, the nonlinear corners (high speed at 10,000 ft, low speed at 30,000 ft) dense.
    Short period: 22 training points (11 linear, 11 nonlinear) + 4 validation.
    Bank to bank: 25 training conditions, 24 flown at both target bank angles
    (30 and 60 deg) and one at 30 deg only (49), + 4 validation. Dutch roll: 23 training
    conditions, 22 at both target sideslips (5 and 10 deg) and one at 5 deg only (45),
    + 4 validation. Validation bank/sideslip targets alternate between the two levels.
    The chapter 6 envelope-coverage cases are defined on the short-period points.
    """
    sp_train = [
        # nonlinear (11): high speed at low altitude, low speed at high altitude
        (0.30, 10e3), (0.35, 10e3), (0.75, 10e3), (0.775, 10e3),
        (0.30, 20e3), (0.80, 20e3),
        (0.30, 30e3), (0.325, 30e3), (0.375, 30e3), (0.75, 30e3), (0.80, 30e3),
        # linear (11): sparse at 20,000 ft
        (0.40, 10e3), (0.60, 10e3), (0.70, 10e3),
        (0.45, 20e3), (0.55, 20e3), (0.65, 20e3),
        (0.40, 30e3), (0.45, 30e3), (0.50, 30e3), (0.55, 30e3), (0.70, 30e3),
    ]
    points = [_pt("short_period", m, h, 4.0) for m, h in sp_train]
    points += [_pt("short_period", m, h, 4.0, "validation") for m, h in THESIS_VALIDATION]
    lat = [(0.30, 10e3), (0.35, 10e3), (0.40, 10e3), (0.45, 10e3), (0.55, 10e3),
           (0.60, 10e3), (0.65, 10e3), (0.70, 10e3), (0.75, 10e3), (0.775, 10e3),
           (0.30, 20e3), (0.40, 20e3), (0.50, 20e3), (0.60, 20e3), (0.70, 20e3),
           (0.80, 20e3),
           (0.30, 30e3), (0.325, 30e3), (0.375, 30e3), (0.40, 30e3), (0.45, 30e3),
           (0.50, 30e3), (0.55, 30e3), (0.70, 30e3), (0.75, 30e3)]
    for man, targets, conds in (("bank_to_bank", (30.0, 60.0), lat),
                                ("dutch_roll", (5.0, 10.0),
                                 [c for c in lat if c not in ((0.45, 10e3), (0.55, 30e3))])):
        for i, (m, h) in enumerate(conds):
            for t in (targets if i < len(conds) - 1 else targets[:1]):
                points.append(_pt(man, m, h, t))
        for i, (m, h) in enumerate(THESIS_VALIDATION):
            points.append(_pt(man, m, h, targets[i % 2], "validation"))
    sp = {(p.mach, p.alt_ft): p.name for p in points
          if p.manoeuvre == "short_period" and p.role == "train"}
    corners_nl = [sp[(0.30, 10e3)], sp[(0.775, 10e3)], sp[(0.30, 30e3)], sp[(0.80, 30e3)]]
    corners_l = [sp[(0.40, 10e3)], sp[(0.70, 10e3)], sp[(0.40, 30e3)], sp[(0.70, 30e3)]]
    nl_all = [sp[c] for c in sp_train[:11]]
    lin_all = [sp[c] for c in sp_train[11:]]
    cases = {
        "1_nonlinear_sparse": tuple(corners_nl),
        "2_nonlinear_dense": tuple(n for n in nl_all if n != sp[(0.30, 20e3)]),
        "3_linear_sparse": tuple(corners_l),
        "4_linear_dense": tuple(lin_all),
        "5_full_sparse": tuple(corners_nl + corners_l),
        "6_full_dense": tuple(nl_all + lin_all),
    }
    return Campaign("thesis", tuple(points), cases=cases)


def quick_campaign():
    """Six manoeuvres (one training and one validation per type) for tests and demos."""
    pts = [_pt("short_period", 0.5, 20000.0, 4.0), _pt("short_period", 0.65, 30000.0, 4.0,
                                                       "validation"),
           _pt("bank_to_bank", 0.5, 20000.0, 30.0), _pt("bank_to_bank", 0.65, 30000.0, 30.0,
                                                        "validation"),
           _pt("dutch_roll", 0.5, 20000.0, 5.0), _pt("dutch_roll", 0.65, 30000.0, 5.0,
                                                     "validation")]
    return Campaign("quick", tuple(pts), record_s=15.0,
                    cases={"sp_train": tuple(p.name for p in pts if p.role == "train"
                                             and p.manoeuvre == "short_period")})


#: Training conditions (Mach, altitude ft) of :func:`reduced_campaign`: four linear-region
#: and four nonlinear-region points around the thesis' validation conditions.
REDUCED_TRAIN = ((0.30, 10000.0), (0.40, 10000.0), (0.70, 10000.0), (0.55, 20000.0),
                 (0.80, 20000.0), (0.30, 30000.0), (0.45, 30000.0), (0.75, 30000.0))
#: Validation conditions of :func:`reduced_campaign`: three of the thesis' four (two
#: linear, one near stall), each inside the training conditions' Mach-altitude hull.
REDUCED_VALIDATION = ((0.50, 10000.0), (0.65, 30000.0), (0.35, 30000.0))


def reduced_campaign():
    """A reduced thesis protocol: 8 training and 3 validation manoeuvres per type.

    The training conditions (:data:`REDUCED_TRAIN`) span the thesis envelope (Mach
    0.3-0.8, 10,000-30,000 ft) with four linear and four nonlinear points; bank-to-bank
    and Dutch-roll targets alternate between the thesis' two levels (30/60 deg, 5/10
    deg). Validation uses three of the thesis' four conditions
    (:data:`REDUCED_VALIDATION`), so every validation manoeuvre lies inside the training
    envelope. Records are 15 s. Cases (chapter 6 on the short-period points):
    ``linear`` (the four linear points), ``nonlinear`` (the four nonlinear ones) and
    ``full`` (all eight). This is the campaign of ``python -m sysid.compare --preset
    quick``: it is not the thesis protocol, and its figures are not the thesis'.
    """
    targets = {"short_period": (4.0, 4.0), "bank_to_bank": (30.0, 60.0),
               "dutch_roll": (5.0, 10.0)}
    points = []
    for man, levels in targets.items():
        points += [_pt(man, m, h, levels[i % 2]) for i, (m, h) in enumerate(REDUCED_TRAIN)]
        points += [_pt(man, m, h, levels[i % 2], "validation")
                   for i, (m, h) in enumerate(REDUCED_VALIDATION)]
    sp = [p for p in points if p.manoeuvre == "short_period" and p.role == "train"]
    cases = {"linear": tuple(p.name for p in sp if p.region == "linear"),
             "nonlinear": tuple(p.name for p in sp if p.region == "nonlinear"),
             "full": tuple(p.name for p in sp)}
    return Campaign("reduced", tuple(points), record_s=15.0, cases=cases)


def preset(name):
    """A campaign preset by name: 'thesis', 'reduced' or 'quick'."""
    presets = {"thesis": thesis_campaign, "reduced": reduced_campaign,
               "quick": quick_campaign}
    if name not in presets:
        raise CampaignError(f"unknown campaign preset {name!r}; valid: {sorted(presets)}.")
    return presets[name]()


#: At most this many problems of a campaign file are listed in one error.
_MAX_PROBLEMS = 20


def _shown(value):
    """A TOML value for a message: numbers plain, strings quoted, tables and arrays short."""
    text = plain(value) if isinstance(value, (numbers.Number, list, tuple)) else repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _table_problems(where, table, spec, required=()):
    """Unknown keys (with the valid ones), missing keys and wrong types of one table."""
    out = [f"{where}: unknown key {k!r} = {_shown(v)}; valid keys: {', '.join(spec)}"
           for k, v in table.items() if k not in spec]
    missing = [k for k in required if k not in table]
    if missing:
        out.append(f"{where}: missing key(s) {', '.join(repr(k) for k in missing)} ("
                   + "; ".join(f"{k}: {spec[k][1]}" for k in missing) + ")")
    out += [f"{where}: {p}" for p in _field_problems(table, spec)]
    return out


def _point_label(i, raw):
    name = raw.get("name") if isinstance(raw, dict) else None
    return f"[[points]] #{i}" + (f" ({name!r})" if isinstance(name, str) else "")


def _file_problems(doc):
    """``(problems, settings, cases, points)`` of a parsed campaign file."""
    problems = [f"unknown table {k!r}; valid tables: [campaign], [cases] and [[points]]"
                for k in doc if k not in FILE_TABLES]
    settings, cases, raw_points = (doc.get("campaign", {}), doc.get("cases", {}),
                                   doc.get("points", []))
    if isinstance(settings, dict):
        problems += _table_problems("[campaign]", settings, CAMPAIGN_KEYS, ("name",))
    else:
        problems.append(f"campaign = {_shown(settings)}: expected a [campaign] table with "
                        f"the keys {', '.join(CAMPAIGN_KEYS)}")
    if isinstance(cases, dict):
        problems += [f"[cases]: {k} = {_shown(v)}: expected a list of test-point names "
                     "(strings)" for k, v in cases.items()
                     if not (isinstance(v, list) and all(isinstance(m, str) for m in v))]
    else:
        problems.append(f"cases = {_shown(cases)}: expected a [cases] table of "
                        "name = [test-point names]")
    points = []
    if not isinstance(raw_points, list):
        problems.append(f"points = {_shown(raw_points)}: expected [[points]] tables, one "
                        "per test point")
        raw_points = []
    for i, raw in enumerate(raw_points, start=1):
        where = _point_label(i, raw)
        if not isinstance(raw, dict):
            problems.append(f"{where} = {_shown(raw)}: expected a table of the keys "
                            f"{', '.join(POINT_KEYS)}")
            continue
        bad = _table_problems(where, raw, POINT_KEYS, POINT_REQUIRED)
        if bad:
            problems += bad
            continue
        raw = dict(raw)
        raw.setdefault("region", classify_region(raw["mach"]))
        try:
            points.append(TestPoint(**raw))
        except CampaignError as err:         # a value outside its range
            text = str(err).removeprefix(f"test point {raw['name']!r}: ")
            problems.append(f"{where}: {text.rstrip('.')}")
    return problems, settings, cases, points


def load_campaign(path):
    """Read a campaign from a TOML file (see :func:`campaign_to_toml` for the layout).

    The file holds a ``[campaign]`` table (the keys of :data:`CAMPAIGN_KEYS`; ``name``
    required), an optional ``[cases]`` table (case name = list of test-point names) and
    one ``[[points]]`` table per test point (the keys of :data:`POINT_KEYS`; those of
    :data:`POINT_REQUIRED` required, ``region`` from the Mach number when left out).

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    Campaign

    Raises
    ------
    CampaignError
        The file cannot be read or is not TOML, or it breaks the layout: an unknown
        table or key (the message lists the valid keys), a missing key, a value of the
        wrong type (a quoted number, say) or outside its range. Every problem of the
        file is listed (up to 20), each naming the table or the point (its number,
        counted from 1, and its name), the key, the value and what is expected.
    """
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
        raise CampaignError(f"cannot read campaign file {path}: {err}") from None
    problems, settings, cases, points = _file_problems(doc)
    if len(problems) == 1:
        raise CampaignError(f"campaign file {path}: {problems[0]}.")
    if problems:
        more = len(problems) - _MAX_PROBLEMS
        raise CampaignError(f"campaign file {path} has {len(problems)} problems:\n  "
                            + "\n  ".join(problems[:_MAX_PROBLEMS])
                            + (f"\n  ... and {more} more" if more > 0 else ""))
    try:
        return Campaign(points=tuple(points), cases={k: tuple(v) for k, v in cases.items()},
                        **settings)
    except CampaignError as err:
        raise CampaignError(f"campaign file {path}: {err}") from None


def _toml_value(v):
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_value(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    return repr(float(v)) if isinstance(v, float) else str(v)


def campaign_to_toml(campaign):
    """Serialise a campaign to TOML text (round-trips through :func:`load_campaign`)."""
    lines = ["[campaign]"]
    for k in ("name", "hold_s", "record_s", "log_rate_hz", "substeps"):
        lines.append(f"{k} = {_toml_value(getattr(campaign, k))}")
    if campaign.plant != "f16":
        lines += [f"{k} = {_toml_value(getattr(campaign, k))}" for k in PLANT_KEYS
                  if getattr(campaign, k) is not None]
    if campaign.cases:
        lines += ["", "[cases]"]
        for k, v in campaign.cases.items():
            lines.append(f"{k} = {_toml_value(list(v))}")
    for p in campaign.points:
        lines += ["", "[[points]]"]
        for k, v in asdict(p).items():
            if v is not None:
                lines.append(f"{k} = {_toml_value(v)}")
    return "\n".join(lines) + "\n"
