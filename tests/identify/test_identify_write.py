"""``codegen identify --write``: the identified modes go into the design file, every other line stays."""

from __future__ import annotations

import hashlib
from importlib import resources

import pytest

from codegen import api
from codegen.cli import main
from codegen.design import load_design
from experiments import record
from shipped import without_tables


@pytest.fixture(scope="module")
def trace_csv(tmp_path_factory):
    d = load_design()
    tr = record(d, "step", outputs=("accelerometer",), seed=4, daq_period_s=0.002)
    path = tmp_path_factory.mktemp("trace") / "run.csv"
    rows = ["# a recorded step", "time [s],reference [m],accelerometer [m/s^2]"]
    rows += [f"{float(t)!r},{float(u)!r},{float(y[0])!r}" for t, u, y in zip(tr.t, tr.u, tr.y)]
    path.write_text("\n".join(rows) + "\n")
    return path


def test_write_puts_the_modes_into_the_shaper_table_and_keeps_every_other_line(tmp_path, trace_csv, capsys):
    original = (resources.files("codegen.design") / "builtin" / "pendulum.toml").read_text()
    design = tmp_path / "crane.toml"
    design.write_text(original)
    design.chmod(0o640)
    assert main(["identify", "--design", str(design), "--trace", str(trace_csv), "--write"]) == 0
    assert "wrote 3 modes into" in capsys.readouterr().out
    new = design.read_text()
    assert oct(design.stat().st_mode & 0o777) == "0o640"
    gone = {ln for ln in original.splitlines() if ln not in new.splitlines()}
    # Only the three keys' lines changed: mode_source and the explicit_modes array (its five lines).
    assert len(gone) == 6 and all(("mode_source" in ln or "explicit_modes" in ln or "wn_rad_s" in ln or ln == "]")
                                  for ln in gone), gone
    d = load_design(str(design))
    assert d.shaper.mode_source == "identified"
    assert d.shaper.identified_trace_sha256 == hashlib.sha256(trace_csv.read_bytes()).hexdigest()
    r = api.identify(load_design(), str(trace_csv))
    want = [(m.wn_rad_s, m.zeta) for m in r.modes if m.energy >= 0.05]
    assert [(m.wn, m.zeta) for m in d.shaper.explicit_modes] == want
    assert {m.source for m in api.design_shaper(d).modes} == {"identified"}
    # Writing again replaces the identified modes (one set of the keys, never two).
    assert main(["identify", "--design", str(design), "--trace", str(trace_csv), "--write"]) == 0
    assert design.read_text() == new


@pytest.mark.parametrize("where,start", [
    ("builtin", "--design: got 'builtin:pendulum', expected a design file path"),
    ("no_shaper", "design.shaper: missing, expected a [shaper] table"),
])
def test_write_refusals_are_one_line_and_change_nothing(where, start, tmp_path, trace_csv, capsys):
    if where == "builtin":
        args = ["--design", "builtin:pendulum"]
        before = None
    else:
        text = (resources.files("codegen.design") / "builtin" / "pendulum.toml").read_text()
        path = tmp_path / "noshaper.toml"
        path.write_text(without_tables(text, "[shaper"))
        assert load_design(str(path)).shaper is None
        before = path.read_bytes()
        args = ["--design", str(path)]
    assert main(["identify", *args, "--trace", str(trace_csv), "--write", "--max-frequency", "40"]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("codegen identify: " + start), line
    if before is not None:
        assert path.read_bytes() == before


def test_write_follows_a_link_and_keeps_unusual_comments(tmp_path, trace_csv):
    text = (resources.files("codegen.design") / "builtin" / "pendulum.toml").read_text()
    # A comment holding U+2028 (TOML allows it) right above a key that must survive.
    text = text.replace('type = "zvd"', '# note:\u2028mode_source = "explicit"\ntype = "zvd"', 1)
    real = tmp_path / "real.toml"
    real.write_text(text)
    link = tmp_path / "link.toml"
    link.symlink_to(real)
    assert main(["identify", "--design", str(link), "--trace", str(trace_csv), "--write"]) == 0
    assert link.is_symlink() and load_design(str(real)).shaper.mode_source == "identified"
    assert '# note:\u2028mode_source = "explicit"\ntype = "zvd"' in real.read_text()


def load_design_text_ok(text: str) -> bool:
    from codegen.design import load_design_text

    return load_design_text(text.encode(), "odd.toml").shaper is not None


def test_write_refuses_keys_it_cannot_rewrite(tmp_path, trace_csv, capsys):
    text = (resources.files("codegen.design") / "builtin" / "gantry_crane.toml").read_text()
    text = without_tables(text, "[shaper.schedule]")   # refused on its own: the next test
    assert "[shaper]" in text
    head, _, tail = text.partition("\n[shaper]")
    body, sep, rest = tail.partition("\n[")
    # explicit_modes as an array of tables, a valid TOML form the line editor does not rewrite
    text = head + "\n[shaper]" + body + "\n[[shaper.explicit_modes]]\nwn_rad_s = 3.0\nzeta = 0.1\n" + sep + rest
    assert load_design_text_ok(text)
    path = tmp_path / "odd.toml"
    path.write_text(text)
    before = path.read_bytes()
    assert main(["identify", "--design", str(path), "--trace", str(trace_csv), "--write", "--max-frequency", "40",
                 "--memory", "8"]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("codegen identify: design.shaper: got 'keys in another form', expected a [shaper] table "
                           "whose mode_source, explicit_modes"), line
    assert path.read_bytes() == before


def test_write_refuses_a_scheduled_shaper(tmp_path, trace_csv, capsys):
    """Identified modes are one operating point's: a file whose shaper follows a parameter
    ([shaper.schedule], the gantry crane's cable length) is left as it was, with one line saying why."""
    path = tmp_path / "crane.toml"
    path.write_text((resources.files("codegen.design") / "builtin" / "gantry_crane.toml").read_text())
    before = path.read_bytes()
    assert main(["identify", "--design", str(path), "--trace", str(trace_csv), "--write", "--max-frequency", "40",
                 "--memory", "8"]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("codegen identify: design.shaper.schedule: got 'L', expected no [shaper.schedule]"), line
    assert path.read_bytes() == before
