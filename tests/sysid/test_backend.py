"""Keras and TensorFlow load without C++ log noise unless the user asked for it."""

import os
import subprocess
import sys

import pytest

pytest.importorskip("keras")

CODE = ("import os, numpy as np; from sysid.backend import load_keras; k = load_keras(); "
        "m = k.Sequential([k.Input((2,)), k.layers.Dense(1)]); m.compile('adam', 'mse'); "
        "m.fit(np.ones((8, 2)), np.ones((8, 1)), verbose=0); "
        "print(os.environ['TF_CPP_MIN_LOG_LEVEL'])")


def _run(env_level):
    env = {k: v for k, v in os.environ.items() if k != "TF_CPP_MIN_LOG_LEVEL"}
    env.pop("KERAS_BACKEND", None)
    if env_level is not None:
        env["TF_CPP_MIN_LOG_LEVEL"] = env_level
    return subprocess.run([sys.executable, "-c", CODE], env=env, capture_output=True,
                          text=True, check=True)


def test_silent_by_default():
    out = _run(None)
    assert out.stdout.strip() == "2"
    assert "oneDNN" not in out.stderr and "absl" not in out.stderr
    assert "cpu_feature_guard" not in out.stderr, out.stderr


def test_user_setting_is_respected():
    out = _run("0")
    assert out.stdout.strip() == "0"          # left as the user set it, nothing hidden
