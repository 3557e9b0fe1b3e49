"""The bare-metal harness and the build API: errors, faults, timeouts, sizes, stack."""

from __future__ import annotations

import time

import pytest

from codegen import targets
from codegen.errors import ToolchainError

from . import stand_in

ADAPTER_H = (
    "#define TRACE_IN_BYTES 4\n#define TRACE_OUT_BYTES 4\n"
    "void trace_init(void);\nvoid trace_step(const void *in_record, void *out_record);\n"
)


def _adapter(tmp_path, body: str):
    (tmp_path / "trace_adapter.h").write_text(ADAPTER_H)
    src = tmp_path / "adapter.c"
    src.write_text('#include <stdint.h>\n#include "trace_adapter.h"\nvoid trace_init(void) {}\n' + body)
    return src


# ----------------------------------------------------------------- pure Python, no toolchain

def test_target_table_rows():
    for name, tgt in targets.PARTS.items():
        assert tgt.name == name
        assert tgt.machine.name in targets.MACHINES
        assert (tgt.fpu is None) == (tgt.float_abi == "soft")
        assert tgt.arch_flags[0] == f"-mcpu={tgt.cpu}"
        assert (targets.baremetal_dir() / tgt.machine.linker_script).is_file()
    assert targets.get_part("m4f").numeric == ("float32",)
    assert targets.get_part("m7").numeric[0] == "float64"
    assert targets.get_part("m0").machine.ram_bytes == 16 * 1024


def test_unknown_part_names_the_known_ones():
    with pytest.raises(ValueError, match="m4f"):
        targets.get_part("m55")


def test_harness_sources_ship_as_package_data():
    folder = targets.baremetal_dir()
    for name in ("startup.S", "main.c", "host_main.c", "sections.ld"):
        assert (folder / name).is_file()


def test_stack_usage_parses_gcc_su_lines(tmp_path):
    su = tmp_path / "x.su"
    su.write_text(
        "x.c:3:6:ctl_step\t24\tstatic\n"
        "x.c:9:6:ctl_vla\t16\tdynamic\n"
        "x.c:12:6:ctl_bounded\t40\tdynamic,bounded\n"
    )
    assert targets.stack_usage(su, "ctl_step") == 24
    assert targets.stack_usage(su, "ctl_bounded") == 40
    with pytest.raises(ValueError, match="unbounded"):
        targets.stack_usage(su, "ctl_vla")
    with pytest.raises(KeyError, match="ctl_step"):
        targets.stack_usage(su, "missing")


def test_toolchain_available_returns_a_reason():
    ok, reason = targets.toolchain_available()
    assert isinstance(ok, bool) and isinstance(reason, str)
    assert ok or "Debian" in reason


# ----------------------------------------------------------------- builds and runs

@pytest.mark.qemu
def test_fast_math_is_refused(tmp_path):
    src = _adapter(tmp_path, "void trace_step(const void *i, void *o) { (void)i; (void)o; }\n")
    with pytest.raises(ValueError, match="ffast-math"):
        targets.build_image("m4f", [src], [tmp_path], extra_cflags=["-ffast-math"])


@pytest.mark.qemu
def test_missing_adapter_header_is_a_value_error(tmp_path):
    src = tmp_path / "a.c"
    src.write_text("int x;\n")
    with pytest.raises(ValueError, match="trace_adapter.h"):
        targets.build_image("m3", [src], [tmp_path])


@pytest.mark.qemu
def test_compile_error_is_a_toolchain_error_with_the_message(tmp_path):
    src = _adapter(tmp_path, "void trace_step(const void *i, void *o) { int unused; (void)i; (void)o; }\n")
    with pytest.raises(ToolchainError, match="unused"):
        targets.build_image("m3", [src], [tmp_path], build_dir=tmp_path / "b")


@pytest.mark.qemu
@pytest.mark.parametrize("target", targets.part_names())
def test_harness_is_clean_under_strict_warnings(tmp_path, target):
    src = _adapter(
        tmp_path,
        "void trace_step(const void *i, void *o) { *(uint32_t *)o = *(const uint32_t *)i + 1u; }\n",
    )
    strict = ["-Wpedantic", "-Wconversion", "-Wshadow", "-Wcast-align", "-Wstrict-prototypes",
              "-Wmissing-prototypes", "-Wundef"]
    for opt in ("-O2", "-Os", "-O0"):
        image = targets.build_image(target, [src], [tmp_path], opt=opt, extra_cflags=strict,
                                    build_dir=tmp_path / f"b{opt}")
        out = targets.run_trace(image, (41).to_bytes(4, "little") * 3)
        assert out == (42).to_bytes(4, "little") * 3


@pytest.mark.qemu
def test_fault_ends_the_run_with_a_message(tmp_path):
    src = _adapter(
        tmp_path,
        "void trace_step(const void *i, void *o)\n"
        "{ (void)i; (void)o; *(volatile uint32_t *)0xfffffff0u = 1u; }\n",
    )
    image = targets.build_image("m3", [src], [tmp_path], build_dir=tmp_path / "b")
    start = time.monotonic()
    with pytest.raises(targets.EmulatorError, match="fault: exception 0x00000003"):
        targets.run_trace(image, bytes(8), timeout=30)
    assert time.monotonic() - start < 10


@pytest.mark.qemu
def test_hung_step_times_out(tmp_path):
    src = _adapter(tmp_path, "void trace_step(const void *i, void *o) { (void)i; (void)o; for (;;) {} }\n")
    image = targets.build_image("m0", [src], [tmp_path], build_dir=tmp_path / "b")
    with pytest.raises(targets.EmulatorTimeout) as info:
        targets.run_trace(image, bytes(8), timeout=2)
    assert isinstance(info.value, TimeoutError) and isinstance(info.value, ToolchainError)


@pytest.mark.qemu
def test_partial_record_is_an_error(build):
    image = build("m3", "q31", 2, "-O2")
    with pytest.raises(targets.EmulatorError, match="ends inside a record"):
        targets.run_trace(image, bytes(10))


@pytest.mark.qemu
def test_empty_trace_gives_empty_output(build):
    assert targets.run_trace(build("m3", "q31", 2, "-O2"), b"") == b""


@pytest.mark.qemu
def test_ram_overflow_fails_the_link(tmp_path):
    src = _adapter(tmp_path, "void trace_step(const void *i, void *o) { (void)i; (void)o; }\n")
    with pytest.raises(ToolchainError, match="RAM overflow"):
        targets.build_image("m0", [src], [tmp_path], stack_bytes=16 * 1024, build_dir=tmp_path / "b")


@pytest.mark.qemu
def test_sizes_of_the_kernel_object_alone(build):
    image = build("m4f", "f32", 2, "-O2")
    kernel = image.object_for("biquad_f32.c")
    sizes = targets.object_sizes(kernel)
    assert sizes["text"] > 0
    assert sizes["rodata"] == sizes["data"] == sizes["bss"] == 0
    assert sizes["flash"] == sizes["text"] + sizes["other"]
    adapter = targets.object_sizes(image.object_for("adapter_f32.c"))
    assert adapter["rodata"] == 4 * 5 * 2  # the coefficient table: 2 sections x 5 float32
    assert adapter["bss"] == 4 * 2 * 2 + 12  # states + the instance struct
    syms = {s.name: s for s in targets.symbols(image.object_for("adapter_f32.c"))}
    assert syms["sb_coeffs"].kind == "rodata" and syms["sb_coeffs"].size == 40
    assert syms["state"].kind == "bss" and syms["state"].size == 16
    whole = targets.image_sizes(image.elf)
    assert whole["flash"] > sizes["flash"]
    assert whole["ram"] >= image.part.machine.stack_bytes


@pytest.mark.qemu
@pytest.mark.parametrize("target,variant", [("m4f", "f32"), ("m7", "f64"), ("m3", "q31"), ("m0", "q31")])
def test_stack_frame_of_the_step(build, target, variant):
    image = build(target, variant, 2, "-O2")
    frame = targets.stack_usage(image.su_file_for(f"biquad_{variant}.c"), f"sb_biquad_{variant}_step")
    assert 0 <= frame <= 128
    counts = targets.measure(image, stand_in.inputs(variant, n=16).tobytes())
    assert frame < counts.stack_peak_bytes < image.part.machine.stack_bytes


def test_stack_depth_walks_the_call_graph(tmp_path):
    ci = tmp_path / "x.ci"
    ci.write_text(
        'graph: { title: "x.c"\n'
        'node: { title: "step" label: "step\\nx.c:1:6\\n16 bytes (static)" }\n'
        'node: { title: "a" label: "a\\nx.c:5:6\\n8 bytes (static)" }\n'
        'node: { title: "b" label: "b\\nx.c:9:6\\n32 bytes (static)" }\n'
        'node: { title: "lib" label: "lib\\n<built-in>" shape : ellipse }\n'
        'edge: { sourcename: "step" targetname: "a" }\n'
        'edge: { sourcename: "step" targetname: "b" }\n'
        'edge: { sourcename: "a" targetname: "lib" }\n'
        "}\n"
    )
    depth = targets.stack_depth([ci], "step")
    assert depth.bytes == 48 and depth.path == ("step", "b") and depth.unknown == ("lib",)
    ci.write_text(ci.read_text() + 'edge: { sourcename: "b" targetname: "step" }\n')
    with pytest.raises(ValueError, match="recursion"):
        targets.stack_depth([ci], "step")


@pytest.mark.qemu
def test_stack_depth_of_the_stand_in(build):
    image = build("m4f", "f32", 2, "-O2")
    depth = targets.stack_depth(image.ci_files(), "trace_step")
    assert depth.path == ("trace_step", "sb_biquad_f32_step") and depth.unknown == ()
    m0 = targets.stack_depth(build("m0", "q31", 2, "-O2").ci_files(), "trace_step")
    assert "__aeabi_lmul" in m0.unknown  # libgcc's 64-bit multiply: no call graph


@pytest.mark.qemu
def test_figures_of_the_kernel(build):
    image = build("m3", "q31", 2, "-Os")
    kernel = stand_in.WORKLOAD / "biquad_q31.c"
    fig = targets.collect_figures(image, stand_in.inputs("q31", n=500).tobytes(), [kernel],
                                  "sb_biquad_q31_step", label="q31")
    assert fig.records == 500 and fig.instructions_min <= fig.instructions_mean <= fig.instructions_max
    assert fig.text == targets.object_sizes(image.object_for(kernel))["text"]
    assert fig.fused_multiply_adds == 0 and fig.stack_depth >= fig.stack_frame
    table = targets.figures_table([fig])
    assert table.count("\n") == 3 and "| m3 | mps2-an385 | q31 | -Os |" in table


@pytest.mark.qemu
def test_exported_sources_build_and_run_with_make(tmp_path, build):
    """write_image_sources gives a board bring-up the same image: make builds it, make run
    runs it, and its output equals build_image's."""
    import shutil
    import subprocess

    if shutil.which("make") is None:
        pytest.skip("make not found")
    dest = tmp_path / "img"
    written = targets.write_image_sources("m4f", dest, opt="-O2")
    assert {p.name for p in written} >= {"startup.S", "main.c", "sections.ld", "mps2-an386.ld", "Makefile"}
    for src in stand_in.sources("f32"):
        shutil.copy(src, dest)
    for h in ("biquad_f32.h", "f32/trace_adapter.h"):
        shutil.copy(stand_in.WORKLOAD / h, dest)
    stand_in.write_coeffs_header(dest, "f32", 2)
    x = stand_in.inputs("f32", n=1000)
    (dest / "trace_in.bin").write_bytes(x.tobytes())
    subprocess.run(["make", "-s", "SOURCES=biquad_f32.c adapter_f32.c", "INCLUDES=-I."], cwd=dest,
                   check=True, capture_output=True)
    subprocess.run(["make", "-s", "run", "SOURCES=biquad_f32.c adapter_f32.c"], cwd=dest,
                   check=True, capture_output=True, timeout=60)
    want = targets.run_trace(build("m4f", "f32", 2, "-O2"), x.tobytes())
    assert (dest / "trace_out.bin").read_bytes() == want
