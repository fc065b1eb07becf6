"""Modelling data sets: which manoeuvres identify which coefficient (thesis section 5.3).

Longitudinal CD, CL and Cm come from the short-period manoeuvres; CY from the
bank-to-bank and Dutch-roll manoeuvres together, Cl from bank to bank, Cn from Dutch
roll. Moments are about the aerodynamic reference point (the tables' own point).
Training and validation are split **by manoeuvre**, following each manoeuvre's role.

Beyond the thesis, ``training_data='global'`` trains every coefficient on every training
manoeuvre of every type (longitudinal models also see the bank-to-banks and Dutch rolls,
where the aircraft flies banked and sideslipping); validation stays on the coefficient's
own manoeuvre types, so the two are scored on the same manoeuvres.
"""

from dataclasses import dataclass

import pandas as pd

from ..errors import SysidError

__all__ = ["COEFFICIENTS", "TRAINING_DATA", "DatasetError", "CoefficientData",
           "coefficient_data"]

#: Coefficient -> (target column of the modelling data set, manoeuvre types, group).
COEFFICIENTS = {
    "CD": ("cd", ("short_period",), "longitudinal"),
    "CL": ("clift", ("short_period",), "longitudinal"),
    "Cm": ("cm_ref", ("short_period",), "longitudinal"),
    "CY": ("cy", ("bank_to_bank", "dutch_roll"), "lateral"),
    "Cl": ("cl_ref", ("bank_to_bank",), "lateral"),
    "Cn": ("cn_ref", ("dutch_roll",), "lateral"),
}


#: Which training manoeuvres a coefficient learns from: its own types (the thesis') or
#: every type.
TRAINING_DATA = ("per_type", "global")


class DatasetError(SysidError, ValueError):
    """A modelling data set cannot be built (unknown coefficient, no manoeuvres...)."""


@dataclass(frozen=True, eq=False)
class CoefficientData:
    """Training and validation samples of one coefficient.

    Attributes
    ----------
    coefficient : str
    target : str
        Column holding the reconstructed coefficient.
    train, validation : pandas.DataFrame
        Rows of the modelling data set; whole manoeuvres only.
    """

    coefficient: str
    target: str
    train: pd.DataFrame
    validation: pd.DataFrame


def coefficient_data(data, coefficient, train_points=None, training_data="per_type"):
    """Split the modelling data set for one coefficient by manoeuvre role.

    Parameters
    ----------
    data : pandas.DataFrame
        From :func:`sysid.coefficients.preprocess.preprocess_logs` (needs ``test_point``,
        ``manoeuvre`` and ``role``).
    coefficient : {'CD', 'CL', 'Cm', 'CY', 'Cl', 'Cn'}
    train_points : sequence of str, optional
        Restrict training to these test points (an envelope-coverage case).
    training_data : {'per_type', 'global'}
        Train on the coefficient's own manoeuvre types (the thesis) or on every
        training manoeuvre; the validation rows are the coefficient's types either way.
    """
    if coefficient not in COEFFICIENTS:
        raise DatasetError(f"unknown coefficient {coefficient!r}; valid: {list(COEFFICIENTS)}.")
    if training_data not in TRAINING_DATA:
        raise DatasetError(f"training_data must be one of {', '.join(TRAINING_DATA)}, got "
                           f"{training_data!r}.")
    for col in ("test_point", "manoeuvre", "role"):
        if col not in data.columns:
            raise DatasetError(f"the modelling data set lacks the column {col!r}; build it "
                               "with sysid.coefficients.preprocess.preprocess_logs.")
    target, manoeuvres, _ = COEFFICIENTS[coefficient]
    rows = data[data["manoeuvre"].isin(manoeuvres)]
    train = (rows if training_data == "per_type" else data)
    train = train[train["role"] == "train"]
    if train_points is not None:
        wanted = set(train_points)
        if not wanted:
            raise DatasetError(f"{coefficient}: the training case is empty.")
        unknown = wanted - set(train["test_point"].astype(str))
        if unknown:
            raise DatasetError(f"{coefficient}: training points {sorted(unknown)} are not "
                               f"training {'/'.join(manoeuvres)} manoeuvres of this data set.")
        train = train[train["test_point"].isin(wanted)]
    validation = rows[rows["role"] == "validation"]
    if train.empty:
        raise DatasetError(f"{coefficient}: no training {'/'.join(manoeuvres)} manoeuvres.")
    if validation.empty:
        raise DatasetError(f"{coefficient}: the campaign has no validation "
                           f"{'/'.join(manoeuvres)} manoeuvres; give some test points "
                           "role = 'validation'.")
    return CoefficientData(coefficient, target, train.reset_index(drop=True),
                           validation.reset_index(drop=True))
