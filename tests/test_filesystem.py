"""File-system faults through the CLI: one line ``PATH: got ..., expected ...``, exit 2, nothing written.

Read-only and permission faults are real ones: a read-only tmpfs mounted in a
private mount namespace (``unshare``), and a mode-555 folder written by an
unprivileged user (``setpriv``; root bypasses mode bits). Each is skipped, with
the reason, only where the mechanism itself is missing.
"""

from __future__ import annotations

import os
import re
import shutil
import stat
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from codegen.cli import main
from codegen.design import MAX_DESIGN_BYTES
from codegen.emit.writer import MANIFEST

ROOT = Path(__file__).resolve().parents[1]
LINE = re.compile(r"^codegen \w+: \S.*: got .+, expected .+$")
NOBODY = 65534


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert LINE.match(lines[0]), lines[0]
    assert "Traceback" not in err
    return lines[0]


def _cli(capsys, *argv) -> tuple[int, str, str]:
    status = main(list(argv))
    cap = capsys.readouterr()
    return status, cap.out, cap.err


def _snapshot(folder: Path) -> dict:
    """Every entry under ``folder`` with its bytes (files) or None (folders)."""
    return {p.relative_to(folder).as_posix(): (p.read_bytes() if p.is_file() else None)
            for p in sorted(folder.rglob("*"))}


def _subprocess(argv, *, timeout=120, env=None, prefix=()):
    full_env = {**os.environ, **(env or {})}
    full_env["PYTHONPATH"] = str(ROOT) + os.pathsep + full_env.get("PYTHONPATH", "")
    return subprocess.run([*prefix, sys.executable, "-m", "codegen", *argv], capture_output=True, text=True,
                          timeout=timeout, env=full_env, cwd=ROOT)


# -- build --out ----------------------------------------------------------------------------------


def test_build_onto_an_existing_file(tmp_path, capsys):
    f = tmp_path / "somefile"
    f.write_text("keep")
    status, out, err = _cli(capsys, "build", "--target", "float32", "--out", str(f))
    assert status == 2 and out == ""
    line = _one_line(err)
    assert "got a path under a file" in line and f"({f} is a file)" in line and "--out" in line
    assert f.read_text() == "keep" and sorted(p.name for p in tmp_path.iterdir()) == ["somefile"]


def test_build_under_an_existing_file(tmp_path, capsys):
    f = tmp_path / "somefile"
    f.write_text("keep")
    status, _, err = _cli(capsys, "build", "--target", "float32", "--out", str(f / "sub"))
    assert status == 2 and f"({f} is a file)" in _one_line(err)
    assert f.read_text() == "keep" and sorted(p.name for p in tmp_path.iterdir()) == ["somefile"]


def test_build_target_folder_is_a_file(tmp_path, capsys):
    target = tmp_path / "pendulum" / "float32"
    target.parent.mkdir()
    target.write_text("keep")
    status, _, err = _cli(capsys, "build", "--target", "float32", "--out", str(tmp_path))
    assert status == 2 and _one_line(err).startswith(f"codegen build: {target}: got a file, expected a folder")
    assert target.read_text() == "keep"


@pytest.mark.parametrize("kind", ["name", "path"])
def test_build_name_or_path_too_long(tmp_path, capsys, kind):
    out = tmp_path / ("n" * 300) if kind == "name" else tmp_path.joinpath(*(["d" * 200] * 25))
    status, _, err = _cli(capsys, "build", "--target", "float32", "--out", str(out))
    assert status == 2 and "ENAMETOOLONG (File name too long)" in _one_line(err)
    assert list(tmp_path.iterdir()) == []


def test_build_into_proc(capsys):
    if not os.path.isdir("/proc/self"):
        pytest.skip("no /proc file system here")
    status, _, err = _cli(capsys, "build", "--target", "float32", "--out", "/proc")
    assert status == 2 and _one_line(err).startswith("codegen build: /proc/pendulum/float32: got ")
    assert not os.path.exists("/proc/pendulum")


def _unshare_ok() -> str | None:
    if shutil.which("unshare") is None:
        return "no unshare(1)"
    mount = "mount -t tmpfs -o ro tmpfs /mnt 2>&1 || mount -t tmpfs -o ro tmpfs /tmp 2>&1"
    probe = subprocess.run(["unshare", "-rm", "sh", "-c", mount], capture_output=True, text=True, check=False)
    return None if probe.returncode == 0 else f"cannot mount a read-only tmpfs in a user namespace: {probe.stdout}"


def test_build_into_a_read_only_file_system(tmp_path):
    why = _unshare_ok()
    if why:
        pytest.skip(why)
    ro = tmp_path / "ro"
    ro.mkdir()
    script = (f'mount -t tmpfs -o ro tmpfs "{ro}" && exec "$@"')
    proc = _subprocess(["build", "--target", "float32", "--out", str(ro / "gen")],
                       prefix=("unshare", "-rm", "sh", "-c", script, "sh"))
    assert proc.returncode == 2 and proc.stdout == ""
    line = _one_line(proc.stderr)
    assert line.startswith(f"codegen build: {ro / 'gen' / 'pendulum' / 'float32'}: got EROFS (Read-only file system)")
    assert list(ro.iterdir()) == []


@pytest.fixture
def shared_tmp():
    """A folder an unprivileged user can enter (pytest's tmp_path is private to root)."""
    folder = Path(tempfile.mkdtemp(prefix="codegen-fs-"))
    folder.chmod(0o755)
    yield folder
    for p in folder.rglob("*"):
        if p.is_dir() and not p.is_symlink():
            p.chmod(0o755)
    shutil.rmtree(folder)


def _as_unprivileged() -> tuple[str, ...]:
    """The command prefix that runs as an unprivileged user, so that mode bits bind."""
    if os.geteuid() != 0:
        return ()
    if shutil.which("setpriv") is None:
        pytest.skip("running as root without setpriv(1): mode bits cannot be made to bind")
    return ("setpriv", f"--reuid={NOBODY}", f"--regid={NOBODY}", "--clear-groups")


@pytest.mark.slow   # the fast lane has the read-only file system (EROFS) on the same --out path
def test_build_into_a_read_only_folder(shared_tmp):
    prefix = _as_unprivileged()
    ro = shared_tmp / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    proc = _subprocess(["build", "--target", "float32", "--out", str(ro)], prefix=prefix,
                       env={"HOME": str(shared_tmp), "CODEGEN_CACHE_DIR": str(shared_tmp / "cache")})
    assert proc.returncode == 2, proc.stderr
    line = _one_line(proc.stderr)
    assert line.startswith(f"codegen build: {ro / 'pendulum' / 'float32'}: got EACCES (Permission denied)")
    assert list(ro.iterdir()) == []


def test_check_with_an_unreadable_generated_file(shared_tmp):
    prefix = _as_unprivileged()
    gen = shared_tmp / "generated"
    shutil.copytree(ROOT / "generated", gen)
    bad = gen / "pendulum" / "float32" / "cg_f32.c"
    bad.chmod(0o000)
    proc = _subprocess(["check", "--out", str(gen)], prefix=prefix, env={"HOME": str(shared_tmp)})
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert _one_line(proc.stderr) == (f"codegen check: {bad}: got EACCES (Permission denied), expected a readable "
                                      f"file (given by --out)")


def test_simulate_with_a_cache_under_a_file(tmp_path):
    (tmp_path / "file").write_text("keep")
    cache = tmp_path / "file" / "cache"
    # a fresh process: this one may hold the compiled plant already
    proc = _subprocess(["simulate", "--duration", "0.01"], env={"CODEGEN_CACHE_DIR": str(cache)})
    assert proc.returncode == 2 and proc.stdout == ""
    assert _one_line(proc.stderr).startswith(f"codegen simulate: {cache}: got ENOTDIR (Not a directory), expected a "
                                             f"writable folder for the C build cache")
    assert (tmp_path / "file").read_text() == "keep"


@pytest.mark.slow   # the fast lane has the cache under a file (ENOTDIR) on the same path
def test_simulate_with_a_read_only_cache(shared_tmp):
    prefix = _as_unprivileged()
    cache = shared_tmp / "cache"
    cache.mkdir()
    cache.chmod(0o555)
    proc = _subprocess(["simulate", "--duration", "0.01"], prefix=prefix,
                       env={"HOME": str(shared_tmp), "CODEGEN_CACHE_DIR": str(cache)})
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert _one_line(proc.stderr).startswith(f"codegen simulate: {cache}: got EACCES (Permission denied)")
    assert list(cache.iterdir()) == []


def test_simulate_plot_path_is_checked_before_the_run(tmp_path, capsys, monkeypatch):
    import firmware_sim.harness

    monkeypatch.setattr(firmware_sim.harness, "simulate", lambda *a, **k: pytest.fail("ran before refusing"))
    (tmp_path / "f").write_text("keep")
    long_name = tmp_path / ("n" * 300 + ".png")
    for plot, found in [(tmp_path / "f" / "a.png", "got ENOTDIR (Not a directory)"),
                        (long_name, "got ENAMETOOLONG (File name too long)")]:
        status, _, err = _cli(capsys, "simulate", "--plot", str(plot))
        assert status == 2 and _one_line(err).startswith(f"codegen simulate: {plot}: {found}, expected")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]


# -- --design -------------------------------------------------------------------------------------


def test_design_dev_zero_is_refused_at_once():
    proc = _subprocess(["build", "--target", "float32", "--design", "/dev/zero", "--out", "/nonexistent/x"],
                       timeout=60)
    assert proc.returncode == 2
    assert _one_line(proc.stderr) == ("codegen build: /dev/zero: got a character device, expected a regular "
                                      "design file")


def test_design_fifo_does_not_hang(tmp_path):
    fifo = tmp_path / "d.toml"
    os.mkfifo(fifo)
    proc = _subprocess(["design", "--design", str(fifo)], timeout=60)
    assert proc.returncode == 2
    assert _one_line(proc.stderr) == f"codegen design: {fifo}: got a FIFO, expected a regular design file"


def test_design_directory_missing_or_too_big(tmp_path, capsys):
    status, _, err = _cli(capsys, "design", "--design", str(tmp_path))
    assert status == 2 and _one_line(err) == (f"codegen design: {tmp_path}: got a directory, "
                                              "expected a regular design file")
    status, _, err = _cli(capsys, "design", "--design", str(tmp_path / "nope.toml"))
    assert status == 2 and _one_line(err) == (f"codegen design: {tmp_path / 'nope.toml'}: got ENOENT (No such file "
                                              f"or directory), expected a readable design file")
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * (MAX_DESIGN_BYTES + 1))
    status, _, err = _cli(capsys, "design", "--design", str(big))
    assert status == 2 and _one_line(err) == (f"codegen design: {big}: got {MAX_DESIGN_BYTES + 1} bytes, expected a "
                                              f"design file of at most {MAX_DESIGN_BYTES} bytes")


def test_an_unexpected_os_error_is_still_one_line(capsys, monkeypatch):
    def boom(*a, **k):
        raise PermissionError(13, "Permission denied", "/some/where")

    monkeypatch.setattr("codegen.api.load_design", boom)     # every command loads its design through the API
    status, _, err = _cli(capsys, "design")
    assert status == 2 and _one_line(err) == ("codegen design: /some/where: got EACCES (Permission denied), expected "
                                              "a file-system operation that succeeds")


# -- modes ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("umask, dir_mode, file_mode", [(0o022, 0o755, 0o644), (0o027, 0o750, 0o640)])
def test_build_gives_the_umask_modes(tmp_path, capsys, umask, dir_mode, file_mode):
    old = os.umask(umask)
    try:
        status, _, err = _cli(capsys, "build", "--target", "q15", "--baremetal", "--out", str(tmp_path / "out"))
    finally:
        os.umask(old)
    assert status == 0, err
    entries = [tmp_path / "out", *(tmp_path / "out").rglob("*")]
    assert any(p.name == MANIFEST for p in entries)
    for p in entries:
        want = dir_mode if p.is_dir() else file_mode
        assert stat.S_IMODE(p.stat().st_mode) == want, (p, oct(p.stat().st_mode))


# The QFT plots take 6 s: both umasks in the full run; the fast lane checks the umask on build and report files.
@pytest.mark.slow
@pytest.mark.parametrize("umask, file_mode", [(0o022, 0o644), (0o027, 0o640)])
def test_plots_get_the_umask_modes(tmp_path, capsys, umask, file_mode):
    old = os.umask(umask)
    try:
        status, _, err = _cli(capsys, "simulate", "--duration", "1", "--plot", str(tmp_path / "run.png"))
        assert status == 0, err
        status, _, err = _cli(capsys, "design", "--design", "builtin:qft_example", "--plot", str(tmp_path / "qft"))
        assert status == 0, err
    finally:
        os.umask(old)
    pngs = [tmp_path / "run.png", *(tmp_path / "qft").glob("*.png")]
    assert len(pngs) > 1
    for p in pngs:
        assert stat.S_IMODE(p.stat().st_mode) == file_mode, (p, oct(p.stat().st_mode))


# -- ownership: only what codegen wrote is replaced -----------------------------------------------


def test_build_refuses_a_folder_with_a_foreign_file_before_any_work(tmp_path, capsys, monkeypatch):
    assert main(["build", "--target", "float32", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    target = tmp_path / "pendulum" / "float32"
    (target / "thesis.tex").write_text("my thesis")
    before = _snapshot(tmp_path)
    monkeypatch.setattr("codegen.emit.render.generate", lambda *a: pytest.fail("computed before refusing"))
    status, out, err = _cli(capsys, "build", "--target", "float32", "--out", str(tmp_path))
    assert status == 2 and out == ""
    line = _one_line(err)
    assert line.startswith(f"codegen build: {target}: got thesis.tex, expected a new path, an empty folder or")
    assert "--force" in line and _snapshot(tmp_path) == before


def test_build_refuses_an_edited_file_and_force_overwrites_only_its_own(tmp_path, capsys):
    assert main(["build", "--target", "float32", "--out", str(tmp_path)]) == 0
    target = tmp_path / "pendulum" / "float32"
    clean = _snapshot(target)
    (target / "build.mk").write_text("# my edit\n")
    (target / "thesis.tex").write_text("my thesis")
    capsys.readouterr()
    status, _, err = _cli(capsys, "build", "--target", "float32", "--out", str(tmp_path))
    assert status == 2 and "got build.mk, thesis.tex, expected" in _one_line(err)
    status, _, err = _cli(capsys, "build", "--target", "float32", "--out", str(tmp_path), "--force")
    assert status == 0, err
    assert (target / "thesis.tex").read_text() == "my thesis"              # never deleted
    assert {k: v for k, v in _snapshot(target).items() if k != "thesis.tex"} == clean
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pendulum"]    # no leftovers
    status, _, err = _cli(capsys, "build", "--target", "float32", "--out", str(tmp_path))
    assert status == 2 and "got thesis.tex, expected" in _one_line(err)  # still not codegen's


def _built_with_a_victim_beside(tmp_path, capsys) -> tuple[Path, Path, Path]:
    """A float32 build under ``out`` and an empty user folder ``victim`` outside it."""
    out, victim = tmp_path / "out", tmp_path / "victim"
    assert main(["build", "--target", "float32", "--out", str(out)]) == 0
    capsys.readouterr()
    victim.mkdir()
    return out, out / "pendulum" / "float32", victim


@pytest.mark.parametrize("force", [False, True])
def test_a_planted_link_and_manifest_never_reach_outside_the_folder(tmp_path, capsys, force):
    """A committed generated folder is someone else's text: a symbolic link in it, listed in its manifest,
    must not let a rebuild (even with --force) remove or write files outside it."""
    import hashlib

    out, target, victim = _built_with_a_victim_beside(tmp_path, capsys)
    (victim / "thesis.tex").write_text("thesis")
    (target / "link").symlink_to(victim)
    digest = hashlib.sha256(b"thesis").hexdigest()
    with open(target / MANIFEST, "a") as fh:
        fh.write(f"{digest}  link/thesis.tex\n")
    status, _, err = _cli(capsys, "build", "--target", "float32", "--out", str(out), *(["--force"] if force else []))
    assert status == 2
    assert _one_line(err).startswith(f"codegen build: {target}/link: got a symbolic link or a file, expected")
    assert (victim / "thesis.tex").read_text() == "thesis"


def test_a_planted_incoming_folder_never_reaches_outside_the_folder(tmp_path, capsys):
    """The leftovers of a killed write are rolled forward on the next run: a planted one must not write
    into (or remove from) a folder a link points at."""
    import hashlib

    out, target, victim = _built_with_a_victim_beside(tmp_path, capsys)
    (victim / "keep.txt").write_text("keep")
    incoming = target / ".codegen-incoming"
    (incoming / "link").mkdir(parents=True)
    (incoming / "link" / "pwned.txt").write_text("pwned")
    (target / "link").symlink_to(victim)
    digest = hashlib.sha256(b"pwned").hexdigest()
    (incoming / MANIFEST).write_text(f"{digest}  link/pwned.txt\n")
    status, _, err = _cli(capsys, "build", "--target", "float32", "--out", str(out), "--force")
    assert status == 2 and "link: got a symbolic link or a file" in _one_line(err)
    assert sorted(p.name for p in victim.iterdir()) == ["keep.txt"]


def test_build_refuses_a_folder_without_a_manifest(tmp_path, capsys):
    target = tmp_path / "pendulum" / "float32"
    target.mkdir(parents=True)
    (target / "pendulum_f32.c").write_text("/* someone's */\n")
    status, _, err = _cli(capsys, "build", "--target", "float32", "--out", str(tmp_path))
    assert status == 2 and "got pendulum_f32.c, expected" in _one_line(err)
    assert (target / "pendulum_f32.c").read_text() == "/* someone's */\n"


def test_build_into_an_empty_folder_and_rebuild_changes_nothing(tmp_path, capsys):
    target = tmp_path / "pendulum" / "float32"
    target.mkdir(parents=True)
    assert main(["build", "--target", "float32", "--out", str(tmp_path)]) == 0
    first = {p: (p.read_bytes(), p.stat().st_mtime_ns, p.stat().st_ino) for p in target.iterdir()}
    assert main(["build", "--target", "float32", "--out", str(tmp_path)]) == 0
    assert {p: (p.read_bytes(), p.stat().st_mtime_ns, p.stat().st_ino) for p in target.iterdir()} == first
    assert "unchanged" in capsys.readouterr().out


def test_baremetal_folders_follow_the_same_rules(tmp_path, capsys):
    machine = tmp_path / "pendulum" / "q31-baremetal" / "m0"
    machine.mkdir(parents=True)
    (machine / "notes.txt").write_text("mine")
    status, _, err = _cli(capsys, "build", "--target", "q31", "--baremetal", "--out", str(tmp_path))
    assert status == 2 and _one_line(err).startswith(f"codegen build: {machine}: got notes.txt, expected")
    assert sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*")) == [
        "pendulum", "pendulum/q31-baremetal", "pendulum/q31-baremetal/m0", "pendulum/q31-baremetal/m0/notes.txt"]


def test_manifest_is_reproducible_and_verifiable(tmp_path):
    # (the gantry crane: the committed pendulum folders also carry their measured compliance sheet)
    for sub in ("a", "b"):
        assert main(["build", "--design", "builtin:gantry_crane", "--target", "q31", "--out", str(tmp_path / sub)]) == 0
    one = (tmp_path / "a" / "gantry_crane" / "q31" / MANIFEST).read_bytes()
    assert one == (tmp_path / "b" / "gantry_crane" / "q31" / MANIFEST).read_bytes()
    assert one == (ROOT / "generated" / "gantry_crane" / "q31" / MANIFEST).read_bytes()
    if shutil.which("sha256sum"):
        subprocess.run(["sha256sum", "--quiet", "--strict", "-c", MANIFEST],
                       cwd=tmp_path / "a" / "gantry_crane" / "q31", check=True)


def test_check_compares_the_manifest(tmp_path, capsys):
    gen = tmp_path / "generated"
    shutil.copytree(ROOT / "generated", gen)
    assert main(["check", "--out", str(gen)]) == 0
    (gen / "pendulum" / "q15" / MANIFEST).write_text("")
    capsys.readouterr()
    assert main(["check", "--out", str(gen)]) == 1
    assert f"differs: {gen / 'pendulum' / 'q15' / MANIFEST}" in capsys.readouterr().out


def test_help_documents_force():
    for command in ("build", "report"):
        proc = _subprocess([command, "--help"], timeout=60)
        assert proc.returncode == 0 and "--force" in proc.stdout and "left alone" in " ".join(proc.stdout.split())
