"""A report as a list of blocks, rendered to Markdown and to HTML from the same content.

Blocks: ``("h", level, text)``, ``("p", text)``, ``("table", header, rows)``,
``("img", path, caption)``. Only what a run measured goes in: callers pass numbers.
"""

import html
from pathlib import Path

from .io import write_text
from .provenance import library_versions

__all__ = ["Report", "fmt", "versions", "subplots"]


def fmt(x):
    """A number for a table: 5 significant digits, '-' for None or NaN."""
    if x is None:
        return "-"
    try:
        xf = float(x)
    except (TypeError, ValueError):
        return str(x)
    if xf != xf:
        return "-"
    return f"{xf:.5g}" if abs(xf) >= 1e-3 or xf == 0 else f"{xf:.4e}"


def versions():
    """Versions of Python, the libraries that make or draw the numbers (NumPy, SciPy,
    pandas, Keras and its backend, TensorFlow...) and this package.

    Recorded in every report's ``summary.json`` so that a figure can be traced to the
    software that produced it; :func:`sysid.provenance.library_versions`.
    """
    return library_versions()


def subplots(nrows=1, ncols=1, figsize=None, **kwargs):
    """A Matplotlib figure and its axes, without pyplot.

    Report figures are made on :class:`matplotlib.figure.Figure` directly, so writing a
    report neither changes the caller's backend (a notebook keeps its inline figures)
    nor leaves figures open; save them with ``fig.savefig(path)``. Arguments as for
    :meth:`matplotlib.figure.Figure.subplots`.
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    return fig, fig.subplots(nrows, ncols, **kwargs)


class Report:
    """Collects blocks; :meth:`write` renders ``report.md`` and ``report.html`` atomically."""

    def __init__(self, title):
        self.title = title
        self.blocks = []

    def h(self, level, text):
        self.blocks.append(("h", level, text))

    def p(self, text):
        self.blocks.append(("p", text))

    def table(self, header, rows):
        self.blocks.append(("table", list(header), [[fmt(c) if not isinstance(c, str) else c
                                                     for c in r] for r in rows]))

    def img(self, path, caption):
        self.blocks.append(("img", str(path), caption))

    def markdown(self):
        out = [f"# {self.title}", ""]
        for b in self.blocks:
            if b[0] == "h":
                out += ["#" * (b[1] + 1) + " " + b[2], ""]
            elif b[0] == "p":
                out += [b[1], ""]
            elif b[0] == "table":
                out.append("| " + " | ".join(b[1]) + " |")
                out.append("|" + "---|" * len(b[1]))
                out += ["| " + " | ".join(r) + " |" for r in b[2]]
                out.append("")
            else:
                out += [f"![{b[2]}]({b[1]})", "", f"*{b[2]}*", ""]
        return "\n".join(out)

    def html(self):
        e = html.escape
        out = ["<!DOCTYPE html>", "<html><head><meta charset='utf-8'>",
               f"<title>{e(self.title)}</title>",
               "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto}"
               "table{border-collapse:collapse}td,th{border:1px solid #999;padding:2px 6px;"
               "text-align:right}img{max-width:100%}</style></head><body>",
               f"<h1>{e(self.title)}</h1>"]
        for b in self.blocks:
            if b[0] == "h":
                out.append(f"<h{b[1] + 1}>{e(b[2])}</h{b[1] + 1}>")
            elif b[0] == "p":
                out.append(f"<p>{e(b[1])}</p>")
            elif b[0] == "table":
                out.append("<table><tr>" + "".join(f"<th>{e(h)}</th>" for h in b[1]) + "</tr>")
                out += ["<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in b[2]]
                out.append("</table>")
            else:
                out.append(f"<figure><img src='{e(b[1])}' alt='{e(b[2])}'>"
                           f"<figcaption>{e(b[2])}</figcaption></figure>")
        out.append("</body></html>")
        return "\n".join(out)

    def write(self, folder):
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        for name, text in (("report.md", self.markdown()), ("report.html", self.html())):
            write_text(folder / name, text)
        return folder / "report.md"
