"""The index of the published reports: ``reports/README.md``'s table, from their records.

Each published report folder holds a ``summary.json`` (a comparison or the
weight-and-balance report) or a ``best.json`` (a search); its ``provenance``
(:func:`sysid.provenance.provenance`) says the command, the commit and the wall time.
The table between the markers of ``reports/README.md`` is written from those records
only, so it cannot drift from them::

    python -m sysid.compare.published            # rewrite the table
    python -m sysid.compare.published --check    # exit 1 when it is stale

A report whose record has no ``provenance`` (published before it existed) is listed as
such, with the command its ``config`` names.
"""

import argparse
import json
import sys
from pathlib import Path

from ..errors import CompareError
from ..io import write_text
from ..provenance import REPO_ROOT

__all__ = ["BEGIN", "END", "PUBLISHED", "record_of", "table", "index_text", "main"]

BEGIN = "<!-- published reports: written by python -m sysid.compare.published -->"
END = "<!-- end of published reports -->"

#: The published report folders under ``reports/``, in the table's order.
PUBLISHED = ("thesis", "thesis_flight_test", "thesis_near_stall",
             "thesis_uncalibrated_compat", "weight_balance_paper", "tune_thesis_Cm",
             "thesis_Cm_headline", "thesis_headline", "jsbsim_c172p")


def record_of(folder):
    """``(command, provenance or None)`` of a published report folder; raises
    :class:`~sysid.errors.CompareError` when it holds neither record."""
    folder = Path(folder)
    for name in ("summary.json", "best.json"):
        path = folder / name
        if path.is_file():
            try:
                doc = json.loads(path.read_text())
            except ValueError as err:
                raise CompareError(f"{path}: not JSON ({err}).") from None
            prov = doc.get("provenance")
            command = (prov or {}).get("command") or doc.get("command") or \
                doc.get("config", {}).get("command")
            return command, prov
    raise CompareError(f"{folder}: no summary.json or best.json; a published report "
                       "folder holds one of them.")


def _wall(prov):
    wall = f"{prov['wall_s']:.0f} s" if prov.get("wall_s") is not None else "-"
    runs = [r for key in ("from_cache", "cv_from_cache")
            for r in (prov.get(key) or {}).get("computed_by", [])]
    trained = sorted({(r.get("commit"), r.get("started"), r.get("training_s"))
                      for r in runs if r.get("commit")}, key=str)
    if trained:
        wall += "; cached results computed by " + ", ".join(
            f"{c[:10]} ({started}" + (f", {t:.0f} s" if t is not None else "") + ")"
            for c, started, t in trained)
    return wall


def table(root=None, folders=PUBLISHED):
    """The Markdown table (one row per published report: folder, command, commit, wall
    time, date) from the records under ``root/reports``."""
    root = Path(root or REPO_ROOT)
    rows = ["| folder | command | commit | wall time | ended (UTC) |", "|---|---|---|---|---|"]
    for name in folders:
        command, prov = record_of(root / "reports" / name)
        if prov is None:
            shown = f"`{command}` (as recorded; see the notes)" if command else "not recorded"
            rows.append(f"| `{name}/` | {shown} | not recorded (published before "
                        "provenance existed) | - | - |")
            continue
        commit = prov.get("commit")
        state = (f"`{commit[:10]}`" + (" (uncommitted changes)" if prov.get("dirty") else "")
                 if commit else "not a checkout")
        rows.append(f"| `{name}/` | `{command}` | {state} | {_wall(prov)} | "
                    f"{prov.get('ended', '-')} |")
    return "\n".join(rows)


def index_text(text, root=None, folders=PUBLISHED):
    """``text`` (``reports/README.md``) with the table of ``folders`` between
    :data:`BEGIN` and :data:`END` rewritten; raises :class:`~sysid.errors.CompareError`
    without them."""
    if BEGIN not in text or END not in text:
        raise CompareError(f"reports/README.md lacks the markers {BEGIN!r} ... {END!r} "
                           "around the table of published reports.")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{BEGIN}\n{table(root, folders)}\n{END}{tail}"


def main(argv=None):
    """``python -m sysid.compare.published [--check]``; returns the exit status."""
    ap = argparse.ArgumentParser(prog="python -m sysid.compare.published",
                                 description="Write (or --check) the table of published "
                                             "reports in reports/README.md from their "
                                             "summary.json / best.json provenance.")
    ap.add_argument("--check", action="store_true",
                    help="exit 1 when the table differs from the records")
    args = ap.parse_args(argv)
    path = REPO_ROOT / "reports" / "README.md"
    try:
        text = path.read_text()
        new = index_text(text)
    except (CompareError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if args.check:
        if new != text:
            print(f"{path}: the table of published reports is stale; run python -m "
                  "sysid.compare.published", file=sys.stderr)
            return 1
        return 0
    if new != text:
        write_text(path, new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
