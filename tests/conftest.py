"""Shared test fixtures.

The aerodynamic tables are never part of the repository: tests read them from the data
folder the package resolves (``F16_AERO_DATA`` or ``../shared/f16_aero``).
"""

import os
import secrets
import shutil
import sys
import tempfile

import numpy as np
import pytest

# Keep TensorFlow's C++ start-up chatter out of the test output.
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")

from f16_model.data import resolve_data_dir


@pytest.fixture(scope="session")
def data_dir():
    return resolve_data_dir()


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)


#: Environment variables the tests point into their temporary Ray folder.
_RAY_ENV = ("RAY_TMPDIR", "RAY_AUTH_TOKEN_PATH")


@pytest.fixture(scope="session", autouse=True)
def ray_temp_dir():
    """The folder of every Ray file this test run writes, removed at the end.

    A local Ray instance writes its session folder (logs, sockets, spilled objects)
    under ``$RAY_TMPDIR/ray`` (default ``/tmp/ray``) and, with token authentication
    (Ray's default), creates ``~/.ray/auth_token``. For the tests both go into one
    temporary folder: ``RAY_TMPDIR`` points to it and ``RAY_AUTH_TOKEN_PATH`` to a token
    written there, for every Ray start of the session (the ``ray_local`` fixture, an
    engine, a subprocess). After the session Ray is shut down, the folder removed and
    the variables restored. Runs outside the tests keep Ray's defaults.
    """
    folder = tempfile.mkdtemp(prefix="sysid-ray-")      # short: Ray's socket paths
    token = os.path.join(folder, "auth_token")
    with open(os.open(token, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600), "w") as f:
        f.write(secrets.token_hex(32))
    saved = {k: os.environ.get(k) for k in _RAY_ENV}
    os.environ.update(RAY_TMPDIR=folder, RAY_AUTH_TOKEN_PATH=token)
    try:
        yield folder
    finally:
        ray = sys.modules.get("ray")
        if ray is not None and ray.is_initialized():
            ray.shutdown()
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        shutil.rmtree(folder, ignore_errors=True)
