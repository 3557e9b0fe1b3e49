"""``codegen build``: emit the C of a design for one target.

``--baremetal`` also writes, for each emulated Cortex-M part of the target, the
bare-metal test image's sources (vector table, linker script, semihosting trace
driver, Makefile with the mandatory flags) with the trace adapter of this design:
a starting point for bringing the controller up on a board, and what
``codegen verify --on qemu`` builds. ``--measure`` measures the generated C on those
parts first and writes the compliance sheet (:mod:`codegen.proof.compliance`) into the
header and the manifest; ``codegen check`` takes a committed sheet as data.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from codegen.commands.paths import require_folder_path
from codegen.numeric import TARGET_NAMES as TARGETS
from codegen.numeric import numeric_target

HELP = "emit the generated C of a design for a target into OUT/<design>/<target>/ (atomic, reproducible)"

FORCE_HELP = ("also write into a folder that holds files codegen did not write or that were edited since "
              "(codegen recognizes its folders by their codegen-manifest.sha256): files of the names codegen "
              "writes are overwritten, the others are left alone")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--target", choices=TARGETS, required=True, help="numeric target")
    p.add_argument("--out", metavar="DIR", default="generated", help="output root (default: generated)")
    p.add_argument("--baremetal", action="store_true",
                   help="also write OUT/<design>/<target>-baremetal/<machine>/: the bare-metal test image sources")
    p.add_argument("--daq", choices=("linux",), default=None,
                   help="also write OUT/<design>/<target>-daq-linux/: the real-time loop for a Linux target computer "
                        "(sim and comedi backends), the controller's shared library with a flat C ABI, a Makefile "
                        "(float32 and float64)")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.add_argument("--measure", action="store_true",
                   help="also measure the C on the target's emulated Cortex-M parts (instructions per step, stack, "
                        "flash, RAM; MISRA findings where cppcheck runs) and write that compliance sheet into the "
                        "header and manifest.json (needs the ARM toolchain and QEMU; seconds per part)")


def _baremetal_files(design, target: str, files: dict[str, bytes], machines) -> dict[str, dict[str, bytes]]:
    from codegen import targets
    from codegen.emit.writer import read_tree
    from codegen.proof.cortex_m import adapter_files

    out = {}
    adapter = {k: v.encode() for k, v in adapter_files(design, target).items()}
    for machine in machines:
        with tempfile.TemporaryDirectory() as tmp:
            targets.write_image_sources(machine, tmp)
            harness = read_tree(Path(tmp))
        out[machine] = {**files, **adapter, **harness}
    return out


def _folders(args, design) -> tuple[Path, dict[str, Path]]:
    """The target folder and, with ``--baremetal``, {machine: image folder}: each part of the target, or
    the part that runs the same code on a roomier board when the state does not fit (``m0-an385``)."""
    from codegen import targets
    from codegen.emit.render import render_context

    root = Path(args.out) / design.name
    machines: tuple[str, ...] = ()
    if args.baremetal:
        state = render_context(design, args.target)["state_bytes"]
        machines = tuple(targets.part_with_room(m, state) for m in numeric_target(args.target).parts)
    return root / args.target, {m: root / f"{args.target}-baremetal" / m for m in machines}


def run(args, out) -> int:
    from codegen import api
    from codegen.emit.writer import MANIFEST, check_destination, write_tree

    require_folder_path(args.out, "--out")
    design = api.load_design(args.design)
    folder, machine_folders = _folders(args, design)
    daq_folder = folder.parent / f"{args.target}-daq-{args.daq}"
    if args.daq is not None:
        from codegen.daq.emit import check_daq_target

        check_daq_target(args.target)
    for f in (folder, *machine_folders.values(), *((daq_folder,) if args.daq else ())):
        # refuse a foreign or unwritable folder before any work
        check_destination(f, force=args.force, option="--out")
    # everything is computed before anything is written; the writer adds the manifest itself
    sheet = api.measure(design, args.target) if args.measure else None
    files = {k: v for k, v in api.generate(design, args.target, compliance=sheet).items() if k != MANIFEST}
    extra = _baremetal_files(design, args.target, files, machine_folders) if args.baremetal else {}
    daq_tree = None
    if args.daq is not None:
        from codegen.daq.emit import daq_files

        daq_tree = daq_files(design, args.target, files)
    changed = write_tree(folder, files, force=args.force, option="--out")
    print(f"{folder}: {len(files)} files {'written' if changed else 'unchanged'}")
    if daq_tree is not None:
        changed = write_tree(daq_folder, daq_tree, force=args.force, option="--out")
        print(f"{daq_folder}: {len(daq_tree)} files {'written' if changed else 'unchanged'}; build with make "
              f"(make comedi for a DAQ card)")
    parts = numeric_target(args.target).parts
    for machine, tree in extra.items():
        sub = machine_folders[machine]
        changed = write_tree(sub, tree, force=args.force, option="--out")
        sources = " ".join(sorted(n for n in tree if n.endswith(".c") and n != "main.c"))
        replaced = ", ".join(p for p in parts if p not in machine_folders)
        instead = "" if machine in parts else (f" (instead of {replaced}: the state does not fit that board's RAM; "
                                                f"the same code)")
        print(f"{sub}: {len(tree)} files {'written' if changed else 'unchanged'}; build with "
              f"make SOURCES=\"{sources}\"{instead}")
    return 0
