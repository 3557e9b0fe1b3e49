"""``codegen check``: regenerate into memory and compare with the committed ``generated/``.

The comparison covers every file ``codegen build`` writes, its manifest
``codegen-manifest.sha256`` included (regenerated in memory like the rest).

Which designs: the one ``--design`` names; without it, the default design
(``builtin:pendulum``) and every other shipped design that has a folder under
``--out`` (``OUT/<design name>/``), so CI's plain ``codegen check`` covers every
committed folder.

A folder built with ``--measure`` is regenerated with its committed compliance sheet (the
measurement is data, like a synthesis record: the check does not re-run QEMU).
A design with a synthesized G or F (``source = "synthesized"``) is resolved
with the committed ``synthesized.json`` as the result when it belongs to the
design (same design hash, generator version and settings): the committed
synthesis is the truth the C is checked against, and the check does not
depend on the machine's floating point. Without a usable committed record the
synthesis runs (seeded) as in ``build``.

A target the generator refuses for this design (a :class:`BuildError`, e.g. a
filter whose poles 16-bit coefficients cannot hold) is up to date when nothing
is committed for it, and stale when a folder is.
"""

from __future__ import annotations

import argparse
import difflib
from pathlib import Path

from codegen.commands.paths import require_folder_path
from codegen.numeric import TARGET_NAMES as TARGETS

HELP = "regenerate every target of the design(s) and diff against the committed generated/ folder"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", metavar="DIR", default="generated", help="folder to compare with (default: generated)")


def _designs(design_arg, out: Path) -> list:
    """The designs to check, unresolved: ``--design``'s, or the default and the shipped ones with a folder."""
    from codegen.design import BUILTIN_DEFAULT, builtin_design_names, load_design

    if design_arg is not None:
        return [load_design(design_arg, resolve=False)]
    designs = [load_design(f"builtin:{BUILTIN_DEFAULT}", resolve=False)]
    for name in builtin_design_names():
        if name == BUILTIN_DEFAULT:
            continue
        d = load_design(f"builtin:{name}", resolve=False)
        if d.name and (out / d.name).is_dir():
            designs.append(d)
    return designs


def _diff(folder: Path, want: dict[str, bytes], have: dict[str, bytes]) -> int:
    stale = 0
    for name in sorted(set(want) | set(have)):
        if want.get(name) == have.get(name):
            continue
        stale += 1
        if name not in have:
            print(f"missing: {folder / name}")
        elif name not in want:
            print(f"extra:   {folder / name}")
        else:
            print(f"differs: {folder / name}")
            diff = difflib.unified_diff(have[name].decode(errors="replace").splitlines(),
                                        want[name].decode(errors="replace").splitlines(),
                                        "committed", "regenerated", lineterm="", n=1)
            for line in list(diff)[:20]:
                print("    " + line)
    return stale


def _committed_sheet(files: dict[str, bytes], folder: Path) -> dict | None:
    """The compliance sheet of a committed manifest (``codegen build --measure``), taken as data:
    the check regenerates the folder with it rather than measuring again. A malformed sheet is
    bad input (one line naming the manifest); an unreadable manifest is left to the diff."""
    import json

    from codegen.emit.compliance import check_sheet
    from codegen.errors import BuildError

    if "manifest.json" not in files:
        return None
    try:
        doc = json.loads(files["manifest.json"])
    except (ValueError, RecursionError):
        return None
    sheet = doc.get("compliance") if isinstance(doc, dict) else None
    if sheet is None:
        return None
    from codegen.proof.compliance import check_sheet_parts

    try:
        check_sheet_parts(check_sheet(sheet), folder.name)
        return sheet
    except BuildError as exc:
        raise BuildError(f"{folder / 'manifest.json'}: {exc}") from None


def run(args, out) -> int:
    from codegen.design import design_argument
    from codegen.design.synthesis_record import RECORD_FILE
    from codegen.design.synthesized import resolve_sources
    from codegen.emit.compliance import code_digest
    from codegen.emit.render import generate
    from codegen.emit.writer import read_tree, with_manifest
    from codegen.errors import BuildError

    require_folder_path(args.out, "--out")
    root = Path(args.out)
    stale = 0
    summary = []
    stale_designs: list[tuple[str, str]] = []
    for design in _designs(args.design, root):
        stale_before = stale
        folders = {t: root / design.name / t for t in TARGETS}
        have = {t: read_tree(folders[t], option="--out") for t in TARGETS}
        committed = next((have[t][RECORD_FILE] for t in TARGETS if RECORD_FILE in have[t]), None)
        design = resolve_sources(design, committed=committed)
        built = []
        sheets = {t: _committed_sheet(have[t], folders[t]) for t in TARGETS}   # malformed: bad input, not staleness
        for target in TARGETS:
            try:
                want = with_manifest(generate(design, target, compliance=sheets[target]))
            except BuildError as exc:
                if have[target]:
                    stale += 1
                    print(f"refused: {folders[target]} is committed, but the generator refuses {target} for this "
                          f"design now: {exc}")
                else:
                    print(f"{design.name} {target}: not built, the generator refuses it: {exc}")
                continue
            stale += _diff(folders[target], want, have[target])
            sheet = sheets[target]
            if sheet is not None and sheet["code_sha256"] != code_digest(generate(design, target)):
                stale += 1
                print(f"stale: {folders[target]}: its compliance sheet was measured on other code than this "
                      f"generator writes; measure again with --measure")
            built.append(target)
        summary.append((design.name, built))
        if stale > stale_before:
            arg = design_argument(design.source)
            measure = " --measure" if any(s is not None for s in sheets.values()) else ""
            stale_designs.append((f"--design {arg} " if arg else "", measure))
    if stale:
        builds = "; ".join(f"`codegen build {d}--target T --out {args.out}{m}`" for d, m in stale_designs)
        print(f"{args.out}/ is stale: {stale} file(s); run {builds} for each target and commit")
        return 1
    if len(summary) == 1:
        print(f"{args.out}/ is up to date ({', '.join(summary[0][1])})")
    else:
        print(f"{args.out}/ is up to date: " + "; ".join(f"{name} ({', '.join(t)})" for name, t in summary))
    return 0
