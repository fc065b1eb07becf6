"""sysid.errors.plain: numbers in error messages read as numbers."""

import numpy as np

from sysid.errors import plain


def test_plain_numbers():
    assert plain(np.float64(0.5)) == "0.5"
    assert plain(np.int64(3)) == "3"
    assert plain(np.bool_(True)) == "True"
    assert plain([np.float64(1.5), 2]) == "[1.5, 2]"
    assert plain(np.array([0.25, 1.0])) == "[0.25, 1.0]"
    assert plain("x") == "'x'"
