"""Every figure the docs cite matches the artifact it names (``tests/doc_citations.py``
states the citation syntax: a Markdown link from the number to a JSON Pointer into a
committed report)."""

from pathlib import Path

import pytest

from .doc_citations import check_files, find_citations, parse_figure

ROOT = Path(__file__).resolve().parents[1]
DOCS = sorted((ROOT / "docs").glob("*.md")) + [ROOT / "benchmarks" / "README.md"]
#: The sweep of issue 21 left this many citations; fewer means figures were lost or the
#: parser stopped finding them.
MIN_CITATIONS = 140


def test_docs_cite_artifacts_that_hold_their_figures():
    citations, problems = check_files(DOCS, ROOT)
    assert not problems, "figures that do not match their artifact:\n" + "\n".join(problems)
    assert len(citations) >= MIN_CITATIONS, (len(citations), MIN_CITATIONS)


def test_citations_spread_over_the_docs():
    citations, _ = check_files(DOCS, ROOT)
    cited = {c.doc.name for c in citations}
    for name in ("compatibility.md", "modelling.md", "weight-balance.md", "cluster.md"):
        assert name in cited, name


# --------------------------------------------------------------- the checker itself

@pytest.fixture
def repo(tmp_path):
    """A repository with one artifact of each kind and a docs folder."""
    (tmp_path / "reports" / "r").mkdir(parents=True)
    (tmp_path / "reports" / "r" / "summary.json").write_text(
        '{"results": {"CD": {"mse": 1.0211812506e-4}, "ok": true, "name": "x"},'
        ' "wall_times_s": {"train adam": 1463.6, "a/b": 0.0075}, "list": [3, 87]}')
    (tmp_path / "reports" / "r" / "results.csv").write_text(
        "rank,cv_mse,activation\n1,7.18e-06,relu\n2,8.77e-06,relu\n")
    (tmp_path / "docs").mkdir()
    return tmp_path


def _check(repo, text):
    doc = repo / "docs" / "page.md"
    doc.write_text(text)
    return check_files([doc], repo)


def test_a_correct_citation_passes(repo):
    cites, problems = _check(repo, (
        "loss [1.02e-4](../reports/r/summary.json#/results/CD/mse), "
        "[1,464 s](../reports/r/summary.json#/wall_times_s/train%20adam), "
        "[0.75 %](../reports/r/summary.json#/wall_times_s/a~1b), "
        "[87 models](../reports/r/summary.json#/list/1), "
        "[7.2e-6](../reports/r/results.csv#/0/cv_mse), "
        "and a plain link to [the summary](../reports/r/summary.json).\n"))
    assert problems == []
    assert len(cites) == 5


def test_a_wrong_figure_is_reported(repo):
    _, problems = _check(repo, "\n\nCD fs2 [1.5e-4](../reports/r/summary.json#/results/CD/mse)\n")
    assert len(problems) == 1
    assert "page.md:3:" in problems[0] and "does not round to '1.5e-4'" in problems[0]
    # Rounding is to the shown precision: 1.0e-4 is 0.021e-4 off, within 0.05e-4;
    # 1.1e-4 is 0.079e-4 off, beyond it.
    _, problems = _check(repo, "[1.0e-4](../reports/r/summary.json#/results/CD/mse)")
    assert problems == []
    _, problems = _check(repo, "[1.1e-4](../reports/r/summary.json#/results/CD/mse)")
    assert len(problems) == 1
    _, problems = _check(repo, "[1.46e3 s](../reports/r/summary.json#/wall_times_s/train%20adam)")
    assert problems == []
    _, problems = _check(repo, "[1,465 s](../reports/r/summary.json#/wall_times_s/train%20adam)")
    assert len(problems) == 1


def test_a_bad_pointer_or_file_is_reported(repo):
    text = ("[1.02e-4](../reports/r/summary.json#/results/CL/mse)\n"        # no key
            "[1.02e-4](../reports/r/summary.json#/list/2)\n"                 # no index
            "[1](../reports/r/summary.json#/results/ok)\n"                   # a boolean
            "[1](../reports/r/summary.json#/results)\n"                      # an object
            "[1](../reports/r/results.csv#/0/activation)\n"                  # not a number
            "[1.02e-4](../reports/q/summary.json#/results/CD/mse)\n"         # no file
            "[1.02e-4](../reports/r/summary.json)\n"                         # no pointer
            "[CD loss](../reports/r/summary.json#/results/CD/mse)\n")        # no figure
    _, problems = _check(repo, text)
    assert len(problems) == 8, problems
    assert "no key 'CL'" in problems[0] and "no index '2'" in problems[1]
    assert "does not exist" in problems[5] and "without a JSON Pointer" in problems[6]
    assert "not a number" in problems[7]


def test_reference_links(repo):
    cites, problems = _check(repo, (
        "| CD | [1.02e-4][cd] | [87][n] |\n| x | [9.9e-5][missing] | [plain][missing] |\n\n"
        "[cd]: ../reports/r/summary.json#/results/CD/mse\n"
        "[N]: ../reports/r/summary.json#/list/1\n"))
    assert [c.text for c in cites] == ["1.02e-4", "87"]
    assert len(problems) == 1 and "[missing] that has no definition" in problems[0]
    _, problems = _check(repo, (
        "[87][n]\n\n[n]: ../reports/r/summary.json#/list/1\n"
        "[n]: ../reports/r/summary.json#/list/0\n"))
    assert len(problems) == 1 and "page.md:4: [n]: redefined" in problems[0]


def test_code_is_not_read(repo):
    cites, problems = _check(repo, (
        "`[9](../reports/r/summary.json#/list/0)`\n\n"
        "```\n[9](../reports/r/summary.json#/list/0)\n```\n"))
    assert cites == [] and problems == []


def test_figures_parse_at_their_precision():
    assert parse_figure("1,464 s") == (1464.0, 0.5, False)
    shown, half, signed = parse_figure("-0.00130")
    assert (shown, signed) == (-0.0013, True) and half == pytest.approx(5e-6)
    shown, half, _ = parse_figure("1.60 % cbar")
    assert shown == pytest.approx(0.016) and half == pytest.approx(5e-5)
    shown, half, _ = parse_figure("2.6e-7")
    assert shown == pytest.approx(2.6e-7) and half == pytest.approx(5e-9)
    assert parse_figure("CD") is None and parse_figure("fs2") is None
    assert find_citations("[x](a.json#/b)")[0].fragment == "/b"
