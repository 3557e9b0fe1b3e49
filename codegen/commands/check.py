"""``codegen check``: regenerate into memory and compare with the committed ``generated/``.

The comparison covers every file ``codegen build`` writes, its manifest
``codegen-manifest.sha256`` included (regenerated in memory like the rest).
"""

from __future__ import annotations

import argparse
import difflib
from pathlib import Path

from codegen.commands.paths import require_folder_path
from codegen.numeric import TARGET_NAMES as TARGETS

HELP = "regenerate every target of the design and diff against the committed generated/ folder"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", metavar="DIR", default="generated", help="folder to compare with (default: generated)")


def run(args, out) -> int:
    from codegen.design import load_design
    from codegen.emit.render import generate
    from codegen.emit.writer import read_tree, with_manifest

    require_folder_path(args.out, "--out")
    design = load_design(args.design)
    stale = 0
    for target in TARGETS:
        folder = Path(args.out) / design.name / target
        want = with_manifest(generate(design, target))
        have = read_tree(folder, option="--out")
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
    if stale:
        print(f"{args.out}/ is stale: {stale} file(s); run `codegen build --target T --out {args.out}` for each "
              f"target and commit")
        return 1
    print(f"{args.out}/ is up to date ({', '.join(TARGETS)})")
    return 0
