"""sysid.progress: plain complete lines without a terminal, a tqdm bar on one."""

import io

from sysid.progress import Progress, say


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_plain_lines_without_a_terminal():
    out = io.StringIO()
    with Progress(40, "training CD", unit="epoch", stream=out) as bar:
        for k in range(37):
            bar.set_postfix(f"loss {1.0 / (k + 1):.3g}")
            bar.update()
    text = out.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    # a line at 10, 20 and 30 of 40 epochs, then the final one (early stop at 37)
    assert [ln.split(":")[1].split()[0] for ln in lines[:3]] == ["10/40", "20/40", "30/40"]
    assert lines[-1].startswith("training CD: done: 37/40 epochs") and "loss 0.027" in lines[-1]
    assert len(lines) == 4


def test_disabled_is_silent():
    out = io.StringIO()
    with Progress(10, "x", stream=out, enabled=False) as bar:
        bar.update(10)
    say("stage", enabled=False, stream=out)
    assert out.getvalue() == ""
    say("stage", stream=out)
    assert out.getvalue() == "stage\n"


def test_terminal_gets_a_tqdm_bar():
    out = _Tty()
    with Progress(5, "flying", unit="chunk", stream=out) as bar:
        bar.update(5)
    assert "flying" in out.getvalue() and "5/5" in out.getvalue()
