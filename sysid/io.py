"""Atomic file writes: the one way this project writes a result file.

A long run may be interrupted at any moment; a reader must then find either the previous
file or the new one, never a half-written one. :func:`atomic_write` writes to an
exclusively created temporary file in the target's folder (``.name.<random>.tmp``),
flushes and ``fsync``-s it, replaces the target with :func:`os.replace` and ``fsync``-s
the folder; on any failure the temporary file is removed and the target is left as it
was. :func:`write_text`, :func:`write_json` and :func:`write_parquet` are the common
cases on top of it.
"""

import contextlib
import json
import os
import secrets
from pathlib import Path

__all__ = ["atomic_write", "write_text", "write_json", "write_parquet"]


def _open_temp(folder, name):
    """Create ``folder/.name.<random>.tmp`` exclusively (mode 0o666 less the umask)."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    for _ in range(100):
        tmp = folder / f".{name}.{secrets.token_hex(4)}.tmp"
        try:
            return os.open(tmp, flags, 0o666), tmp
        except FileExistsError:
            continue
    raise FileExistsError(f"cannot create a temporary file for {name!r} in {folder}.")


def _fsync_dir(folder):
    """Make a rename in ``folder`` durable (POSIX; a no-op where directories can't be opened)."""
    if os.name != "posix":
        return
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write(path, write):
    """Write a file atomically: a temporary file in the same folder, fsync, ``os.replace``.

    Parameters
    ----------
    path : str or path-like
        Target file. Its folder must exist.
    write : callable
        ``write(f)`` writes the content to ``f``, a binary file object open for writing.

    Returns
    -------
    pathlib.Path
        The target.

    Raises
    ------
    OSError
        The file cannot be written (the target is then left as it was).
    Exception
        Whatever ``write`` raises, after the temporary file was removed: the target is
        left as it was (absent, or with its previous content).
    """
    path = Path(path)
    folder = path.parent
    fd, tmp = _open_temp(folder, path.name)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _fsync_dir(folder)
    return path


def write_text(path, text, encoding="utf-8"):
    """Write ``text`` to ``path`` atomically (:func:`atomic_write`); returns the path."""
    data = text.encode(encoding)
    return atomic_write(path, lambda f: f.write(data))


def write_json(path, doc, **dumps_kwargs):
    """Write ``json.dumps(doc, **dumps_kwargs)`` to ``path`` atomically; returns the path.

    The document is serialised before the file is opened, so a document that cannot be
    serialised leaves no trace.
    """
    return write_text(path, json.dumps(doc, **dumps_kwargs))


def write_parquet(path, frame, **kwargs):
    """Write a DataFrame to ``path`` as Parquet atomically (``frame.to_parquet``;
    ``index=False`` unless given); returns the path."""
    kwargs.setdefault("index", False)
    return atomic_write(path, lambda f: frame.to_parquet(f, **kwargs))
