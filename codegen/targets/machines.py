"""The part table: which Cortex-M core, FPU and emulated machine each part is.

A *part* is a Cortex-M core as the generated C is compiled for it; a *numeric target* (float32,
q31, ...) is the arithmetic of that C (:mod:`codegen.numeric`). The two are never called by each
other's name.

A :class:`Part` is what the generated C is compiled for (``-mcpu``, ``-mfpu``,
``-mfloat-abi``) and where it runs (a QEMU machine, described by a
:class:`Machine`: memory map, SysTick clock, linker script). The table is plain
data; :func:`get_part` looks a row up by name.

Every row is checked by the tests against what the emulator reports (CPUID,
MVFR0/MVFR1) and against the toolchain (the flags select an existing multilib).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Machine", "Part", "MACHINES", "PARTS", "get_part", "part_names", "part_with_room", "HARNESS_RAM_BYTES"]


@dataclass(frozen=True)
class Machine:
    """One QEMU machine (``qemu-system-arm -machine NAME``).

    Parameters
    ----------
    name : str
        QEMU machine name, for example ``"mps2-an386"``.
    description : str
        What the machine models.
    cpu : str
        The only CPU the machine accepts (QEMU refuses another), as ``-mcpu`` spells it.
    flash_origin, flash_bytes : int
        Region the linker script uses for code and constants (bytes).
    ram_origin, ram_bytes : int
        Region the linker script uses for data, bss, heap and stack (bytes).
    systick_hz : int
        SysTick's processor clock in QEMU (Hz); converts ticks to instructions.
    linker_script : str
        File name of the machine's script in ``templates/baremetal``.
    stack_bytes, heap_bytes : int
        Default main-stack and heap reserves of the test image (bytes).
    """

    name: str
    description: str
    cpu: str
    flash_origin: int
    flash_bytes: int
    ram_origin: int
    ram_bytes: int
    systick_hz: int
    linker_script: str
    stack_bytes: int
    heap_bytes: int


@dataclass(frozen=True)
class Part:
    """A Cortex-M part: what the C is compiled for and where it runs.

    Parameters
    ----------
    name : str
        Short name used on the command line and in reports, for example ``"m4f"``.
    numeric : tuple of str
        Numeric targets whose C this part runs
        (``"float32"``, ``"float64"``, ``"q31"``, ``"q15"``).
    cpu : str
        ``-mcpu`` value.
    fpu : str or None
        ``-mfpu`` value, None on a part without FPU.
    float_abi : str
        ``-mfloat-abi`` value: ``"hard"`` with an FPU, ``"soft"`` without.
    machine : Machine
        Where the image runs.
    note : str
        One line for reports: what the FPU does with the numeric targets' arithmetic.
    """

    name: str
    numeric: tuple[str, ...]
    cpu: str
    fpu: str | None
    float_abi: str
    machine: Machine
    note: str = ""

    @property
    def arch_flags(self) -> tuple[str, ...]:
        """Flags that select the core, FPU and ABI (compile and link alike)."""
        flags = [f"-mcpu={self.cpu}", "-mthumb"]
        if self.fpu is not None:
            flags.append(f"-mfpu={self.fpu}")
        flags.append(f"-mfloat-abi={self.float_abi}")
        return tuple(flags)


_MPS2_MAP = dict(
    flash_origin=0x00000000,
    flash_bytes=4 * 1024 * 1024,  # ZBT SSRAM1
    ram_origin=0x20000000,
    ram_bytes=4 * 1024 * 1024,  # ZBT SSRAM2&3
    systick_hz=25_000_000,  # SYSCLK of every MPS2 FPGA image in QEMU
    stack_bytes=16 * 1024,
    heap_bytes=1024,
)

MACHINES: dict[str, Machine] = {
    m.name: m
    for m in (
        Machine(
            name="mps2-an385",
            description="ARM MPS2 with the AN385 FPGA image: Cortex-M3, no FPU",
            cpu="cortex-m3",
            linker_script="mps2-an385.ld",
            **_MPS2_MAP,
        ),
        Machine(
            name="mps2-an386",
            description="ARM MPS2 with the AN386 FPGA image: Cortex-M4 with FPv4-SP-D16 (single precision)",
            cpu="cortex-m4",
            linker_script="mps2-an386.ld",
            **_MPS2_MAP,
        ),
        Machine(
            name="mps2-an500",
            description="ARM MPS2 with the AN500 FPGA image: Cortex-M7 with FPv5-D16 (double precision)",
            cpu="cortex-m7",
            linker_script="mps2-an500.ld",
            **_MPS2_MAP,
        ),
        Machine(
            name="microbit",
            description="BBC micro:bit v1, nRF51822: Cortex-M0, no FPU, 256 KiB flash, 16 KiB RAM",
            cpu="cortex-m0",
            flash_origin=0x00000000,
            flash_bytes=256 * 1024,
            ram_origin=0x20000000,
            ram_bytes=16 * 1024,
            systick_hz=16_000_000,  # HCLK of the nRF51 in QEMU
            linker_script="microbit.ld",
            stack_bytes=2 * 1024,
            heap_bytes=256,
        ),
    )
}

PARTS: dict[str, Part] = {
    t.name: t
    for t in (
        Part(
            name="m4f",
            numeric=("float32",),
            cpu="cortex-m4",
            fpu="fpv4-sp-d16",
            float_abi="hard",
            machine=MACHINES["mps2-an386"],
            note="float32 on the single-precision FPU (float64 would be software-emulated)",
        ),
        Part(
            name="m7",
            numeric=("float64", "float32"),
            cpu="cortex-m7",
            fpu="fpv5-d16",
            float_abi="hard",
            machine=MACHINES["mps2-an500"],
            note="float64 and float32 on the double-precision FPU (QEMU's M7: MVFR0 0x10110221)",
        ),
        Part(
            name="m3",
            numeric=("q31", "q15"),
            cpu="cortex-m3",
            fpu=None,
            float_abi="soft",
            machine=MACHINES["mps2-an385"],
            note="fixed point; 32x32->64 multiply in hardware (SMULL/SMLAL)",
        ),
        Part(
            name="m0",
            numeric=("q31", "q15"),
            cpu="cortex-m0",
            fpu=None,
            float_abi="soft",
            machine=MACHINES["microbit"],
            note="fixed point; ARMv6-M has no 32x32->64 multiply (__aeabi_lmul), 16 KiB of RAM",
        ),
        Part(
            name="m0-an385",
            numeric=("q31", "q15"),
            cpu="cortex-m0",
            fpu=None,
            float_abi="soft",
            machine=MACHINES["mps2-an385"],
            note=(
                "ARMv6-M code run on the AN385's Cortex-M3 (4 MiB of RAM), for images that do not "
                "fit the micro:bit's 16 KiB; same instructions, so the same counts"
            ),
        ),
    )
}


def part_names() -> list[str]:
    """Names of every part, in table order."""
    return list(PARTS)


def get_part(target: str | Part) -> Part:
    """Look a part up by name (a :class:`Part` is returned as is).

    Raises
    ------
    ValueError
        When no part has that name; the message lists the known names.
    """
    if isinstance(target, Part):
        return target
    try:
        return PARTS[target]
    except (KeyError, TypeError):
        raise ValueError(
            f"part: got {target!r}, expected one of {', '.join(PARTS)}"
        ) from None


HARNESS_RAM_BYTES = 1024
"""RAM the test image's own data and the C library's take besides stack, heap and the state (B)."""


def part_with_room(part: str, state_bytes: int) -> str:
    """``part``, or the part running the same code on a machine with room for ``state_bytes``.

    The micro:bit's 16 KiB cannot hold a large delay line beside the harness's stack and heap;
    ``m0-an385`` runs the same ARMv6-M code (same instructions, so the same counts) on the
    AN385's 4 MiB. A part whose machine has room is returned as is.
    """
    p = get_part(part)
    m = p.machine
    if state_bytes + m.stack_bytes + m.heap_bytes + HARNESS_RAM_BYTES <= m.ram_bytes:
        return p.name
    for q in PARTS.values():
        qm = q.machine
        if (q.cpu == p.cpu and q.numeric == p.numeric and q.float_abi == p.float_abi
                and state_bytes + qm.stack_bytes + qm.heap_bytes + HARNESS_RAM_BYTES <= qm.ram_bytes):
            return q.name
    return p.name   # nothing bigger: the link reports the overflow
