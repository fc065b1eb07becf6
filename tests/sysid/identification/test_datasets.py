"""Modelling data sets per coefficient, split by manoeuvre."""

import pytest

from sysid.coefficients.preprocess import preprocess_logs
from sysid.identification.datasets import COEFFICIENTS, DatasetError, coefficient_data


@pytest.fixture(scope="module")
def data(ideal_logs):
    return preprocess_logs(ideal_logs)


@pytest.mark.parametrize("coef", list(COEFFICIENTS))
def test_split_by_manoeuvre_and_roles(data, coef):
    cd = coefficient_data(data, coef)
    _, mans, _ = COEFFICIENTS[coef]
    assert set(cd.train.manoeuvre) <= set(mans) and set(cd.validation.manoeuvre) <= set(mans)
    assert set(cd.train.role) == {"train"} and set(cd.validation.role) == {"validation"}
    assert set(cd.train.test_point).isdisjoint(set(cd.validation.test_point))


def test_errors(data):
    with pytest.raises(DatasetError, match="unknown coefficient"):
        coefficient_data(data, "CQ")
    no_val = data[data.role == "train"]
    with pytest.raises(DatasetError, match="no validation"):
        coefficient_data(no_val, "Cm")
    with pytest.raises(DatasetError, match="empty"):
        coefficient_data(data, "Cm", train_points=[])
    with pytest.raises(DatasetError, match="not training"):
        coefficient_data(data, "Cm", train_points=["nope"])


@pytest.mark.parametrize("coef", list(COEFFICIENTS))
def test_global_training_data_is_every_training_manoeuvre_with_the_same_validation(data, coef):
    own = coefficient_data(data, coef)
    every = coefficient_data(data, coef, training_data="global")
    train = data[data.role == "train"]
    assert len(every.train) == len(train) > len(own.train)
    assert set(every.train.manoeuvre) == set(train.manoeuvre)
    assert set(every.train.role) == {"train"}
    assert every.validation.equals(own.validation)
    with pytest.raises(DatasetError, match="training_data must be one of per_type, global, "
                                           "got 'all'"):
        coefficient_data(data, coef, training_data="all")
