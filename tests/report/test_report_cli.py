"""``codegen report`` on bad input: one line per problem, exit 2, nothing written; the folder swap is atomic."""

from __future__ import annotations

import os
import types

import pytest

from codegen.cli import main


def _run(capsys, *argv):
    status = main(["report", *argv])
    cap = capsys.readouterr()
    return status, cap.out, cap.err


def test_registered_with_the_cli():
    from codegen.commands import REGISTRY

    assert REGISTRY["report"].__name__ == "codegen.commands.report"


def test_bad_design_file(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[design]\nname = 'Bad Name'\n")
    out = tmp_path / "out"
    status, _, err = _run(capsys, "--design", str(bad), "--out", str(out))
    assert status == 2 and err.startswith("codegen report: ") and "design.name" in err
    assert not out.exists()


def test_missing_design_file(tmp_path, capsys):
    status, _, err = _run(capsys, "--design", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "out"))
    assert status == 2 and len(err.strip().splitlines()) == 1 and f"{tmp_path / 'nope.toml'}: got ENOENT" in err
    assert not (tmp_path / "out").exists()


def test_design_without_shaper(tmp_path, capsys, builtin_text):
    text = builtin_text.split("[shaper]")[0]
    (tmp_path / "d.toml").write_text(text)
    status, _, err = _run(capsys, "--design", str(tmp_path / "d.toml"), "--out", str(tmp_path / "out"))
    assert status == 2 and err.strip() == ("codegen report: shaper: missing, expected a [shaper] table (the report "
                                           "compares shaped and unshaped runs)")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("argv, field", [
    (["--samples", "10"], "--samples"),
    (["--workers", "0"], "--workers"),
    (["--verify-duration", "-1"], "--verify-duration"),
    (["--verify-duration", "nan"], "--verify-duration"),
])
def test_bad_options(tmp_path, capsys, argv, field):
    status, _, err = _run(capsys, *argv, "--out", str(tmp_path / "out"))
    assert status == 2 and err.strip().startswith(f"codegen report: {field}: got ")
    assert not (tmp_path / "out").exists()


def test_bad_target_is_an_argparse_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["report", "--target", "q31", "--out", str(tmp_path / "out")])
    assert exc.value.code == 2 and not (tmp_path / "out").exists()


def test_out_must_not_be_a_file_or_a_foreign_folder(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("keep")
    status, _, err = _run(capsys, "--out", str(f))
    assert status == 2 and "--out" in err and f.read_text() == "keep"
    foreign = tmp_path / "src"
    foreign.mkdir()
    (foreign / "main.c").write_text("int main(void) { return 0; }\n")
    status, _, err = _run(capsys, "--out", str(foreign))
    assert status == 2 and f"{foreign}: got main.c, expected" in err and "--force" in err
    assert sorted(p.name for p in foreign.iterdir()) == ["main.c"]


class _Section:
    def __init__(self, fail=False, png="x.png"):
        self.fail = fail
        self.png = png
        self.monte_carlo = types.SimpleNamespace(timing=lambda: {"batch_s": 0.0})

    def plot(self, folder):
        if self.fail:
            raise RuntimeError("drawing failed")
        (folder / self.png).write_bytes(b"\x89PNG")
        return []


def _fake_report(fail=False, png="x.png"):
    sections = {k: _Section(fail and k == "payload", png) for k in ("plant", "qft", "shaper", "closed_loop", "payload")}
    return types.SimpleNamespace(options=types.SimpleNamespace(target="float32", workers=1), timing_s={}, started=0.0,
                                 firmware=types.SimpleNamespace(plot=lambda folder: [], file_bytes={"a.h": b"x"}),
                                 **sections)


@pytest.fixture
def fake_pages(monkeypatch):
    """The page and metrics of a report, without computing one: ``pages[0]`` is the next index.html."""
    from codegen.report import html_page, metrics

    pages = ["<html>old</html>"]
    monkeypatch.setattr(metrics, "report_metrics", lambda report, figures, timing: {"n": 1})
    monkeypatch.setattr(html_page, "render_page", lambda m: pages[0])
    return pages


def test_write_replaces_a_previous_report_atomically(tmp_path, fake_pages):
    from codegen.report.write import write_report

    out = tmp_path / "rep"
    write_report(_fake_report(png="stale.png"), out)
    assert (out / "figures" / "stale.png").exists()
    fake_pages[0] = "<html>new</html>"
    write_report(_fake_report(), out)
    assert (out / "index.html").read_text() == "<html>new</html>" and not (out / "figures" / "stale.png").exists()
    assert (out / "generated" / "float32" / "a.h").read_bytes() == b"x"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]       # no temporary or old folder left


def test_a_failure_while_writing_leaves_the_previous_report(tmp_path, fake_pages):
    from codegen.report.write import write_report

    out = tmp_path / "rep"
    write_report(_fake_report(), out)
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    fake_pages[0] = "<html>new</html>"
    with pytest.raises(RuntimeError, match="drawing failed"):
        write_report(_fake_report(fail=True), out)
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]
    with pytest.raises(RuntimeError):
        write_report(_fake_report(fail=True), tmp_path / "new")
    assert not (tmp_path / "new").exists()


def _no_computation(monkeypatch):
    import codegen.report

    monkeypatch.setattr(codegen.report, "build_report", lambda *a, **k: pytest.fail("computed before refusing"))


def _tree(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() if p.is_file() else None
            for p in sorted(folder.rglob("*"))}


def test_a_folder_with_an_old_report_and_a_user_file_is_refused_before_any_work(tmp_path, capsys, monkeypatch):
    _no_computation(monkeypatch)
    out = tmp_path / "thesis"
    out.mkdir()
    (out / "index.html").write_text("<html>old</html>")
    (out / "metrics.json").write_text("{}")
    (out / "thesis.tex").write_text("\\documentclass{book}")
    before = _tree(tmp_path)
    status, stdout, err = _run(capsys, "--out", str(out))
    lines = err.strip().splitlines()
    assert status == 2 and stdout == "" and len(lines) == 1 and "Traceback" not in err
    assert lines[0].startswith(f"codegen report: {out}: got index.html, metrics.json, thesis.tex, expected a new path")
    assert "--force" in lines[0] and _tree(tmp_path) == before


def test_out_dot_in_a_user_folder_is_refused_at_once(tmp_path, capsys, monkeypatch):
    _no_computation(monkeypatch)
    (tmp_path / "index.html").write_text("<html>mine</html>")
    (tmp_path / "metrics.json").write_text("{}")
    (tmp_path / "thesis.tex").write_text("mine")
    before = _tree(tmp_path)
    monkeypatch.chdir(tmp_path)
    status, _, err = _run(capsys, "--out", ".")
    assert status == 2 and len(err.strip().splitlines()) == 1
    assert err.startswith("codegen report: .: got index.html, metrics.json, thesis.tex, expected")
    assert _tree(tmp_path) == before


def test_an_edited_report_file_is_refused(tmp_path, capsys, monkeypatch, fake_pages):
    from codegen.report.write import write_report

    out = tmp_path / "rep"
    write_report(_fake_report(), out)
    (out / "index.html").write_text("<html>my notes</html>")
    _no_computation(monkeypatch)
    status, _, err = _run(capsys, "--out", str(out))
    assert status == 2 and f"{out}: got index.html, expected" in err
    assert (out / "index.html").read_text() == "<html>my notes</html>"


def _fake_run(monkeypatch, fake_pages):
    import codegen.report
    from codegen.report import metrics

    square = {"settling_unshaped_s": 1.0, "settling_shaped_s": 0.5, "peak_force_unshaped_n": 2.0,
              "peak_force_shaped_n": 1.0}
    monkeypatch.setattr(metrics, "report_metrics", lambda report, figures, timing: {"checks": {"square": square}})
    monkeypatch.setattr(codegen.report, "build_report", lambda design, options: _fake_report())


def test_force_writes_beside_user_files_and_never_deletes_them(tmp_path, capsys, monkeypatch, fake_pages):
    _fake_run(monkeypatch, fake_pages)
    out = tmp_path / "thesis"
    out.mkdir()
    (out / "thesis.tex").write_text("mine")
    (out / "index.html").write_text("<html>mine</html>")
    status, _, err = _run(capsys, "--out", str(out), "--force")
    assert status == 0, err
    assert (out / "thesis.tex").read_text() == "mine" and (out / "index.html").read_text() == "<html>old</html>"
    assert (out / "figures" / "x.png").is_file() and (out / "codegen-manifest.sha256").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["thesis"]


@pytest.mark.parametrize("umask, dir_mode, file_mode", [(0o022, 0o755, 0o644), (0o027, 0o750, 0o640)])
def test_report_files_get_the_umask_modes(tmp_path, fake_pages, umask, dir_mode, file_mode):
    import stat

    from codegen.report.write import write_report

    old = os.umask(umask)
    try:
        write_report(_fake_report(), tmp_path / "rep")
    finally:
        os.umask(old)
    entries = [tmp_path / "rep", *(tmp_path / "rep").rglob("*")]
    assert any(p.suffix == ".png" for p in entries)
    for p in entries:
        assert stat.S_IMODE(p.stat().st_mode) == (dir_mode if p.is_dir() else file_mode), p


def test_help_states_the_real_defaults(capsys):
    from codegen.commands import report

    with pytest.raises(SystemExit):
        main(["report", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    parser = __import__("argparse").ArgumentParser()
    report.add_arguments(parser)
    default = parser.get_default("verify_duration")
    assert f"equivalence check, s (default: {default:g})" in text and "--force" in text
