"""Figures in the docs, checked against the artifacts they cite.

A measured figure in ``docs/*.md`` (a loss, an error, a count of models, a time...) is
written as a Markdown link whose text is the number and whose target is the artifact
that holds it, relative to the page, with a JSON Pointer (RFC 6901) as the fragment::

    [1.02e-4](../reports/thesis_uncalibrated_compat/summary.json#/results/features/CD/long_fs2/overall/mse)

It renders as a clickable number. In a table, or where one artifact is cited often, the
reference form keeps the text readable: ``[1.02e-4][cd-fs2]`` with the definition
``[cd-fs2]: ../reports/...summary.json#/results/...`` on a line of its own (usually at
the end of the section). The rules:

* Artifacts are JSON files (the pointer walks objects and arrays) and CSV files (read
  as an array of rows, each an object keyed by the header: ``results.csv#/3/cv_mse``
  is the fourth data row's ``cv_mse``). The file must lie inside the repository.
* The pointer is percent-decoded first (a space is ``%20``), then ``~1`` is ``/`` and
  ``~0`` is ``~`` in each token. It must resolve to a number (a CSV cell that reads as
  one); ``true``/``false``, strings, objects and ``null`` are errors.
* The link text is a number, optionally signed, with thousands separators (``1,464``),
  a decimal part and an exponent (``1.0e-5``), then an optional unit (``s``, ``lbf``,
  ``deg``...). The number is the artifact value *rounded to the shown precision*: the
  check is ``|shown - value| <= half a unit of the last shown digit`` (for ``1.0e-5``:
  0.05e-5; for ``1,464``: 0.5).
* A unit starting with ``%`` means the artifact holds a fraction, shown in per cent:
  ``[0.75 %](...)`` cites 0.0075 (tolerance 0.00005).
* An unsigned figure may quote a magnitude: ``[81 lbf]`` matches -80.6 as well as 80.6.
  A signed one (``-0.00130``) must match the sign.

Links to a ``.json``/``.csv`` file without a fragment are ordinary links unless their
text is a number, which is an error (a figure without its pointer), as is a figure in a
reference whose label is not defined. Code spans and fenced code blocks are not read.
"""

import csv
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import unquote

__all__ = ["Citation", "find_citations", "parse_figure", "resolve_pointer", "check_citation",
           "conflicting_definitions", "check_files"]

#: ``[text](target)`` (inline), ``[text][label]`` (reference) and ``[label]: target``
#: (the reference's definition, on a line of its own).
_INLINE = re.compile(r"\[(?P<text>[^\[\]\n]+)\]\((?P<target>[^()\s]+)\)")
_REFERENCE = re.compile(r"\[(?P<text>[^\[\]\n]+)\]\[(?P<label>[^\[\]\n]+)\]")
_DEFINITION = re.compile(r"^ {0,3}\[(?P<label>[^\[\]\n]+)\]:[ \t]*(?P<target>\S+)[ \t]*$", re.M)
#: A target that is an artifact: a ``.json`` or ``.csv`` file, with an optional fragment
#: (a number linked to an artifact without a pointer is reported).
_ARTIFACT = re.compile(r"^(?P<file>[^#]+\.(?:json|csv))(?:#(?P<fragment>.*))?$")
_FIGURE = re.compile(r"^\s*(?P<sign>[-+\u2212]?)(?P<int>\d{1,3}(?:,\d{3})+|\d+)"
                     r"(?:\.(?P<frac>\d+))?(?:[eE](?P<exp>[-+]?\d+))?"
                     r"(?:\s*(?P<unit>[^\d\s].*?))?\s*$")
_FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", re.M | re.S)
#: A code span: matching backtick runs, not across a blank line (as in Markdown).
_CODE_SPAN = re.compile(r"(`+)(?!`)(?:(?!\n[ \t]*\n).)*?(?<!`)\1(?!`)", re.S)


@dataclass(frozen=True)
class Citation:
    """One cited figure: where it is and what it cites."""
    doc: Path
    line: int
    text: str
    file: str
    fragment: str | None
    label: str | None = None        # the reference label, for ``[text][label]``

    def where(self, root):
        try:
            doc = self.doc.relative_to(root)
        except ValueError:
            doc = self.doc
        target = self.file + ("#" + self.fragment if self.fragment is not None else "")
        if self.label is not None:
            return f"{doc}:{self.line}: [{self.text}][{self.label}] ({target or 'undefined'})"
        return f"{doc}:{self.line}: [{self.text}]({target})"


def _blank(match):
    """Replace a code span or block by spaces, keeping the line breaks."""
    return re.sub(r"[^\n]", " ", match.group(0))


def find_citations(text, doc=Path("<doc>")):
    """Every link of ``text`` (Markdown) to a JSON or CSV file, outside code, in order.

    A reference ``[text][label]`` whose label has no definition is returned with
    ``file=""`` (it renders as plain text, so a figure in it cites nothing).
    """
    text = _CODE_SPAN.sub(_blank, _FENCE.sub(_blank, text))
    defined = {}
    for m in _DEFINITION.finditer(text):       # the first definition wins, as in Markdown
        defined.setdefault(m.group("label").strip().lower(), m.group("target"))
    found = []
    for m in _INLINE.finditer(text):
        found.append((m.start(), m.group("text"), m.group("target"), None))
    for m in _REFERENCE.finditer(text):
        label = m.group("label").strip()
        found.append((m.start(), m.group("text"), defined.get(label.lower(), ""), label))
    out = []
    for start, label_text, target, label in sorted(found):
        a = _ARTIFACT.match(target)
        if a is None and not (label is not None and target == ""):
            continue                           # a link to something else
        out.append(Citation(Path(doc), text.count("\n", 0, start) + 1, label_text.strip(),
                            a.group("file") if a else "", a.group("fragment") if a else None,
                            label))
    return out


def parse_figure(text):
    """``(shown, half_unit, signed)`` of a figure's link text, or None if not a number.

    ``shown`` and ``half_unit`` are in the artifact's units (a ``%`` unit divides both by
    100); ``signed`` says whether the text carries a sign.
    """
    m = _FIGURE.match(text)
    if not m:
        return None
    frac = m.group("frac") or ""
    exp = int(m.group("exp") or 0)
    digits = m.group("int").replace(",", "") + ("." + frac if frac else "")
    shown = float(digits) * 10.0 ** exp
    half = 0.5 * 10.0 ** (exp - len(frac))
    unit = (m.group("unit") or "").strip()
    if unit.startswith("%"):
        shown, half = shown / 100.0, half / 100.0
    sign = m.group("sign")
    if sign in ("-", "\u2212"):
        shown = -shown
    return shown, half, bool(sign)


def _load(path):
    if path.suffix == ".csv":
        with open(path, newline="") as f:
            return list(csv.DictReader(f))
    return json.loads(path.read_text())


def resolve_pointer(doc, fragment):
    """The value at JSON Pointer ``fragment`` (URI fragment, percent-encoded) of ``doc``.

    Raises ``LookupError`` naming the first token that does not resolve.
    """
    pointer = unquote(fragment)
    if pointer == "":
        return doc
    if not pointer.startswith("/"):
        raise LookupError(f"pointer {pointer!r} does not start with '/'")
    node, walked = doc, ""
    for raw in pointer[1:].split("/"):
        token = raw.replace("~1", "/").replace("~0", "~")
        if isinstance(node, dict):
            if token not in node:
                raise LookupError(f"no key {token!r} under {walked or '/'!r}")
            node = node[token]
        elif isinstance(node, list):
            if not re.fullmatch(r"0|[1-9]\d*", token) or int(token) >= len(node):
                raise LookupError(f"no index {token!r} under {walked or '/'!r} "
                                  f"(an array of {len(node)})")
            node = node[int(token)]
        else:
            raise LookupError(f"{walked!r} is a {type(node).__name__}, not an object "
                              f"or array: cannot take {token!r}")
        walked += "/" + raw
    return node


def _as_number(value):
    if isinstance(value, bool) or value is None:
        return None
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str):                 # a CSV cell
        try:
            return float(value)
        except ValueError:
            return None
    return None


def check_citation(c, root, cache=None):
    """The problem with citation ``c`` (a sentence), or None when it holds."""
    cache = {} if cache is None else cache
    figure = parse_figure(c.text)
    if c.file == "":
        if figure is not None:
            return f"a figure in a reference [{c.label}] that has no definition"
        return None                            # not a link at all (e.g. a footnote)
    if c.fragment is None:
        if figure is not None:
            return "a figure linked to an artifact without a JSON Pointer fragment"
        return None                            # an ordinary link to a file
    if figure is None:
        return "the link text is not a number (a citation's text is the figure)"
    root = Path(root).resolve()
    path = (c.doc.parent / unquote(c.file)).resolve()
    if not path.is_relative_to(root):
        return f"the artifact {path} lies outside the repository"
    if not path.is_file():
        return f"the artifact {c.file} does not exist"
    if path not in cache:
        try:
            cache[path] = _load(path)
        except (OSError, ValueError) as err:
            return f"the artifact {c.file} cannot be read ({err})"
    try:
        value = resolve_pointer(cache[path], c.fragment)
    except LookupError as err:
        return f"the pointer does not resolve: {err}"
    number = _as_number(value)
    if number is None or not math.isfinite(number):
        return f"the pointer resolves to {value!r:.60}, not a finite number"
    shown, half, signed = figure
    actual = number if signed else abs(number)
    slack = 1e-9 * max(abs(shown), abs(actual))          # binary rounding of the text
    if abs(shown - actual) > half + slack:
        return (f"the artifact holds {number!r}, which does not round to {c.text!r} "
                f"(allowed: {shown:g} +/- {half:g})")
    return None


def conflicting_definitions(text):
    """``(line, label)`` of each reference definition that redefines an earlier label
    with another target (Markdown, and this checker, keep the first)."""
    text = _CODE_SPAN.sub(_blank, _FENCE.sub(_blank, text))
    seen, out = {}, []
    for m in _DEFINITION.finditer(text):
        label = m.group("label").strip().lower()
        if label in seen and seen[label] != m.group("target"):
            out.append((text.count("\n", 0, m.start()) + 1, m.group("label")))
        seen.setdefault(label, m.group("target"))
    return out


def check_files(paths, root):
    """``(citations, problems)`` of the Markdown files ``paths``; each problem a line
    ``doc:line: [text](target): reason``."""
    citations, problems, cache = [], [], {}
    for p in paths:
        p = Path(p).resolve()
        text = p.read_text()
        for line, label in conflicting_definitions(text):
            try:
                name = p.relative_to(Path(root).resolve())
            except ValueError:
                name = p
            problems.append(f"{name}:{line}: [{label}]: redefined with another target")
        for c in find_citations(text, p):
            why = check_citation(c, root, cache)
            if c.fragment is not None:
                citations.append(c)
            if why:
                problems.append(f"{c.where(Path(root).resolve())}: {why}")
    return citations, problems
