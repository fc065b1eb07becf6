"""Keras (and TensorFlow, where it is the backend) imported without their C++ log noise.

TensorFlow writes oneDNN, CPU-feature and absl lines, and grappler's "Not handling type
DT_DOUBLE" warnings, straight to the process' file descriptor 2, before Python can
intervene. Unless the user has set ``TF_CPP_MIN_LOG_LEVEL`` (then nothing is changed),
:func:`load_keras` sets it to ``2`` (errors only) and imports TensorFlow with file
descriptor 2 pointed at ``/dev/null``: the lines it writes while loading are dropped,
Python exceptions are not (they are raised after descriptor 2 is restored). Every
``sysid`` module gets Keras and TensorFlow through this module.
"""

import contextlib
import os
import sys

__all__ = ["load_keras", "load_tensorflow"]


_STATE = {"set_by_us": False}


@contextlib.contextmanager
def _fd2_to_devnull():
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):          # no real descriptor 2 (embedded interpreters)
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _import_tf_quietly():
    if "tensorflow" in sys.modules:
        return
    if os.environ.get("TF_CPP_MIN_LOG_LEVEL") is None:
        os.environ["TF_CPP_MIN_LOG_LEVEL"] = "2"
        _STATE["set_by_us"] = True
    if not _STATE["set_by_us"]:
        return
    with _fd2_to_devnull():
        try:
            import tensorflow  # noqa: F401
        except ImportError:               # another backend, or the ml extra is missing
            pass


def load_tensorflow():
    """``import tensorflow``, quietly (see the module docstring)."""
    _import_tf_quietly()
    import tensorflow
    return tensorflow


def load_keras():
    """``import keras``, quietly (see the module docstring); returns the module."""
    if "keras" not in sys.modules and os.environ.get("KERAS_BACKEND", "tensorflow") \
            == "tensorflow":
        _import_tf_quietly()
    import keras
    return keras
