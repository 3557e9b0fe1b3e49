"""Building the bare-metal test image with arm-none-eabi-gcc.

:func:`build_image` compiles the caller's sources and the hand-written harness
(``templates/baremetal``: ``startup.S``, ``main.c``) one object per source, and
links them with the machine's linker script and newlib-nano + rdimon
(semihosting). Every C source gets the project's mandatory flags::

    -std=c99 -ffp-contract=off -Wall -Wextra -Werror -fstack-usage
    -ffunction-sections -fdata-sections -fno-common

``-ffp-contract=off`` keeps GCC from fusing ``a*b + c`` into a fused
multiply-add on FPU parts (Cortex-M4F, M7), which would round differently from
the reference; ``-ffast-math`` and friends are refused. ``extra_cflags`` come
after the mandatory flags, so a negative control can pass
``-ffp-contract=fast`` to undo the protection on purpose.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from collections.abc import Iterable, Mapping, Sequence

from codegen.targets.machines import Part, get_part
from codegen.targets.toolchain import baremetal_dir, run_tool, tool

__all__ = [
    "Image",
    "build_image",
    "write_image_sources",
    "MANDATORY_CFLAGS",
    "OPT_LEVELS",
    "HARNESS_SOURCES",
]

MANDATORY_CFLAGS = (
    "-std=c99",
    "-ffp-contract=off",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-fstack-usage",
    "-ffunction-sections",
    "-fdata-sections",
    "-fno-common",
)
# Analysis only (no effect on the code): the call graph behind stack_depth().
ANALYSIS_CFLAGS = ("-fcallgraph-info=su",)
OPT_LEVELS = ("-O0", "-O1", "-O2", "-O3", "-Os", "-Og")
HARNESS_SOURCES = ("startup.S", "main.c")
_FORBIDDEN = ("-ffast-math", "-Ofast", "-funsafe-math-optimizations", "-fassociative-math")
ADAPTER_HEADER = "trace_adapter.h"
# QEMU -icount shift of every run (qemu.py reads it; it is here because qemu.py imports this module):
# the virtual clock advances 2**ICOUNT_SHIFT ns per instruction.
ICOUNT_SHIFT = 8


@dataclass(frozen=True)
class Image:
    """A linked bare-metal image and the objects it was built from.

    Attributes
    ----------
    part : Part
        The Cortex-M part it was compiled for and runs on.
    elf : Path
        The linked image (``qemu-system-arm -kernel``).
    opt : str
        Optimization level, for example ``"-O2"``.
    cflags : tuple of str
        Full compile flags of the C sources (architecture, mandatory, opt, extra).
    objects : Mapping[str, Path]
        Object file of each caller source, keyed by the source path as given.
    harness_objects : Mapping[str, Path]
        Object files of the harness (``startup.S``, ``main.c``).
    map_file : Path
        The linker map.
    build_dir : Path
        Where everything was written.
    """

    part: Part
    elf: Path
    opt: str
    cflags: tuple[str, ...]
    objects: Mapping[str, Path]
    harness_objects: Mapping[str, Path]
    map_file: Path
    build_dir: Path
    link_flags: tuple[str, ...] = field(default=())

    def object_for(self, source: str | os.PathLike) -> Path:
        """Object file of one caller source, given by its path or its file name."""
        key = str(source)
        if key in self.objects:
            return self.objects[key]
        matches = [obj for src, obj in self.objects.items() if Path(src).name == Path(key).name]
        if len(matches) == 1:
            return matches[0]
        raise KeyError(f"no object for source {key!r}; sources: {', '.join(self.objects)}")

    def su_file_for(self, source: str | os.PathLike) -> Path:
        """The ``-fstack-usage`` file (``.su``) of one caller source."""
        return self.object_for(source).with_suffix(".su")

    def ci_files(self) -> list[Path]:
        """The ``-fcallgraph-info`` files of every C object (caller and harness)."""
        objs = [*self.objects.values(), *self.harness_objects.values()]
        return [o.with_suffix(".ci") for o in objs if o.with_suffix(".ci").is_file()]


def _check_cflags(extra: Sequence[str]) -> None:
    for flag in extra:
        if flag in _FORBIDDEN:
            raise ValueError(
                f"extra_cflags: {flag} is not allowed (it breaks IEEE semantics and bit-exactness)"
            )


def build_image(
    part: str | Part,
    sources: Iterable[str | os.PathLike],
    include_dirs: Iterable[str | os.PathLike] = (),
    opt: str = "-O2",
    extra_cflags: Sequence[str] = (),
    *,
    build_dir: str | os.PathLike | None = None,
    defines: Mapping[str, str | int] | None = None,
    stack_bytes: int | None = None,
    heap_bytes: int | None = None,
) -> Image:
    """Compile and link a bare-metal test image for one Cortex-M part.

    Parameters
    ----------
    part : str or Part
        Part name (``"m4f"``, ``"m7"``, ``"m3"``, ``"m0"``, ...) or a :class:`Part`.
    sources : iterable of path
        The caller's C (or ``.S``) sources: the code under test and an adapter that
        defines ``trace_init`` and ``trace_step``.
    include_dirs : iterable of path
        ``-I`` folders; one of them must hold ``trace_adapter.h`` (record sizes).
    opt : str
        Optimization level, ``"-O2"`` or ``"-Os"`` (any of :data:`OPT_LEVELS`).
    extra_cflags : sequence of str
        Flags appended after the mandatory ones (so they win); ``-ffast-math`` and
        the like raise ``ValueError``.
    build_dir : path, optional
        Output folder (created); a fresh temporary folder by default.
    defines : mapping, optional
        ``-DNAME=VALUE`` for every source.
    stack_bytes, heap_bytes : int, optional
        Main stack and heap reserves (bytes); the machine's defaults otherwise.

    Returns
    -------
    Image

    Raises
    ------
    ValueError
        Bad arguments: unknown part or optimization level, forbidden flag, no
        ``trace_adapter.h``, two sources with the same file stem.
    codegen.errors.ToolchainError
        A tool is missing, or compiling or linking failed (the message holds the
        compiler's output).
    """
    tgt = get_part(part)
    if opt not in OPT_LEVELS:
        raise ValueError(f"opt: got {opt!r}, expected one of {', '.join(OPT_LEVELS)}")
    extra = tuple(extra_cflags)
    _check_cflags(extra)
    srcs = [Path(s) for s in sources]
    if not srcs:
        raise ValueError("sources: expected at least one source (the adapter with trace_step)")
    for s in srcs:
        if not s.is_file():
            raise ValueError(f"sources: {s} does not exist")
    incs = [Path(d).resolve() for d in include_dirs]
    if not any((d / ADAPTER_HEADER).is_file() for d in incs):
        raise ValueError(
            f"include_dirs: none of {[str(d) for d in incs]} holds {ADAPTER_HEADER} "
            "(it defines TRACE_IN_BYTES and TRACE_OUT_BYTES)"
        )
    stems = [s.stem for s in srcs]
    dup = sorted({x for x in stems if stems.count(x) > 1})
    if dup:
        raise ValueError(f"sources: two sources share the file stem {dup[0]!r}")

    out = Path(build_dir) if build_dir is not None else Path(tempfile.mkdtemp(prefix="codegen-image-"))
    out.mkdir(parents=True, exist_ok=True)
    out = out.resolve()
    objdir = out / "obj"
    objdir.mkdir(exist_ok=True)
    harness = baremetal_dir()
    gcc = tool("gcc")

    define_flags = tuple(f"-D{k}={v}" for k, v in sorted((defines or {}).items()))
    cflags = tgt.arch_flags + MANDATORY_CFLAGS + ANALYSIS_CFLAGS + (opt,) + extra + define_flags
    inc_flags = tuple(f"-I{d}" for d in incs)

    def compile_one(src: Path, obj: Path) -> None:
        run_tool([gcc, *cflags, *inc_flags, "-c", str(src.resolve()), "-o", str(obj)],
                 cwd=out, what=f"compiling {src.name} for {tgt.name}")

    objects: dict[str, Path] = {}
    for src in srcs:
        obj = objdir / f"{src.stem}.o"
        compile_one(src, obj)
        objects[str(src)] = obj
    harness_objects: dict[str, Path] = {}
    for name in HARNESS_SOURCES:
        obj = objdir / f"harness_{Path(name).stem}.o"
        compile_one(harness / name, obj)
        harness_objects[name] = obj

    machine = tgt.machine
    stack = machine.stack_bytes if stack_bytes is None else int(stack_bytes)
    heap = machine.heap_bytes if heap_bytes is None else int(heap_bytes)
    elf = out / f"image-{tgt.name}.elf"
    map_file = out / f"image-{tgt.name}.map"
    link_flags = tgt.arch_flags + (
        "-nostartfiles",
        "--specs=nano.specs",
        "--specs=rdimon.specs",
        f"-L{harness}",
        f"-T{harness / machine.linker_script}",
        "-Wl,--gc-sections",
        f"-Wl,--defsym=__stack_size={stack}",
        f"-Wl,--defsym=__heap_size={heap}",
        f"-Wl,-Map={map_file}",
    )
    run_tool(
        [gcc, *link_flags, *map(str, harness_objects.values()), *map(str, objects.values()),
         "-lm", "-o", str(elf)],
        cwd=out, what=f"linking the {tgt.name} image",
    )
    return Image(
        part=tgt,
        elf=elf,
        opt=opt,
        cflags=cflags,
        objects=objects,
        harness_objects=harness_objects,
        map_file=map_file,
        build_dir=out,
        link_flags=link_flags,
    )


def write_image_sources(part: str | Part, dest: str | os.PathLike, opt: str = "-O2") -> list[Path]:
    """Write the harness sources and a Makefile for one part into ``dest``, for a board bring-up.

    The Makefile compiles with exactly the flags :func:`build_image` uses; ``make
    SOURCES="controller.c adapter.c" INCLUDES=-Iinclude`` builds ``image.elf`` and
    ``make run`` runs it under QEMU in the current folder (``trace_in.bin`` in,
    ``trace_out.bin`` and ``trace_ticks.bin`` out). Returns the files written.
    """
    tgt = get_part(part)
    if opt not in OPT_LEVELS:
        raise ValueError(f"opt: got {opt!r}, expected one of {', '.join(OPT_LEVELS)}")
    out = Path(dest)
    out.mkdir(parents=True, exist_ok=True)
    harness = baremetal_dir()
    machine = tgt.machine
    written = []
    for name in (*HARNESS_SOURCES, "sections.ld", machine.linker_script):
        shutil.copyfile(harness / name, out / name)
        written.append(out / name)

    join = " ".join
    cflags = join(MANDATORY_CFLAGS + (opt,))
    text = (
        f"# Bare-metal test image, part {tgt.name}: {machine.description}.\n"
        "# Written by codegen.targets.write_image_sources.\n"
        "#   make SOURCES=\"controller.c adapter.c\" INCLUDES=-Iinclude\n"
        "#   make run     (trace_in.bin -> trace_out.bin, trace_ticks.bin)\n"
        "CC = arm-none-eabi-gcc\n"
        f"ARCH = {join(tgt.arch_flags)}\n"
        f"CFLAGS = $(ARCH) {cflags}\n"
        "LDFLAGS = $(ARCH) -nostartfiles --specs=nano.specs --specs=rdimon.specs -L. "
        f"-T{machine.linker_script} -Wl,--gc-sections "
        f"-Wl,--defsym=__stack_size={machine.stack_bytes} "
        f"-Wl,--defsym=__heap_size={machine.heap_bytes}\n"
        "SOURCES ?=\nINCLUDES ?=\n"
        "OBJS = startup.o main.o $(SOURCES:.c=.o)\n\n"
        "image.elf: $(OBJS)\n\t$(CC) $(LDFLAGS) $(OBJS) -lm -o $@\n\n"
        "%.o: %.c\n\t$(CC) $(CFLAGS) $(INCLUDES) -c $< -o $@\n\n"
        "%.o: %.S\n\t$(CC) $(CFLAGS) -c $< -o $@\n\n"
        "run: image.elf\n"
        f"\tqemu-system-arm -machine {machine.name} -display none -monitor none -serial none "
        "-semihosting-config enable=on,target=native "
        f"-icount shift={ICOUNT_SHIFT},align=off,sleep=off -kernel image.elf\n\n"
        ".PHONY: run\n"
    )
    (out / "Makefile").write_text(text)
    written.append(out / "Makefile")
    return written
