"""The controller as a shared library with a flat C ABI (issue 16, item 4): loaded through ctypes,
it runs the closed loop against the nonlinear plant with the Python reference's every code,
command and plant state, for every shipped design with a plant, on both float targets."""

from __future__ import annotations

import ctypes
import subprocess

import pytest

import codegen
from codegen.daq.abi import AbiController, load_abi
from codegen.daq.emit import daq_context
from codegen.proof.equivalence import compare_runs
from codegen.reference import reference_for
from firmware_sim.harness import simulate
from firmware_sim.scenarios import make_scenario
from helpers import need, shipped_with_plant

DESIGNS = shipped_with_plant()
ABI = ("abi_version", "state_bytes", "period_s", "create", "destroy", "init", "reset", "step", "set_shaper",
       "command", "status", "direction")


@pytest.fixture(autouse=True)
def _tools():
    need("make", "cc")


def _library(name: str, target: str):
    design = codegen.load_design(f"builtin:{name}")
    ctx = daq_context(design, target)
    path = codegen.daq_library(design, target)
    return design, ctx, path, load_abi(path, ctx["abi"], ctx["ctype"])


def _scenario(design, seconds: float):
    sim = design.simulation
    return make_scenario("square", period_s=design.sampling.control_period_s, duration_s=seconds,
                         amplitude_m=sim.amplitude, square_period_s=seconds / 2)


@pytest.mark.parametrize("name", DESIGNS)
@pytest.mark.parametrize("target", ["float32", "float64"])
def test_the_library_runs_the_closed_loop_bit_for_bit(name, target):
    design, ctx, _, lib = _library(name, target)
    sc = _scenario(design, 3.0)
    shaped = design.shaper is not None
    ctl = AbiController(lib, ctx["abi"])
    got = simulate(design, ctl, sc, shaper=shaped)
    ctl.close()
    want = simulate(design, reference_for(design, target), sc, shaper=shaped)
    cmp = compare_runs(name, got, want, target)
    assert cmp.identical, cmp
    assert got.metrics == want.metrics


@pytest.mark.parametrize("target", ["float32", "float64"])
def test_caller_allocated_state_is_the_size_the_library_reports(target):
    design, ctx, _, lib = _library("pendulum", target)
    abi = ctx["abi"]
    size = getattr(lib, f"{abi}_state_bytes")()
    assert size == ctx["state_bytes"]
    assert getattr(lib, f"{abi}_period_s")() == design.sampling.control_period_s
    init = getattr(lib, f"{abi}_init")
    buf = (ctypes.c_uint64 * ((size + 15) // 8))()           # 8-byte aligned, 8 bytes spare
    assert init(ctypes.addressof(buf), size - 1) == -1       # too small
    assert init(ctypes.addressof(buf) + 4, size) == -1       # misaligned
    assert init(None, size) == -1
    assert init(ctypes.addressof(buf), size) == 0
    # the caller's state and a library handle step alike
    h = getattr(lib, f"{abi}_create")()
    step, reset = getattr(lib, f"{abi}_step"), getattr(lib, f"{abi}_reset")
    reset(ctypes.addressof(buf), 0.0, 0)
    reset(h, 0.0, 0)
    for k in range(2000):
        raw = (k * 3) % 65536
        assert step(ctypes.addressof(buf), 0.2, raw) == step(h, 0.2, raw)
    getattr(lib, f"{abi}_destroy")(h)


def test_only_the_abi_is_exported():
    need("nm")
    _, ctx, path, _ = _library("flexible_joint", "float64")
    out = subprocess.run(["nm", "-D", "--defined-only", str(path)], capture_output=True, text=True, check=True).stdout
    exported = sorted(line.split()[-1] for line in out.splitlines() if " T " in line)
    assert exported == sorted(f"{ctx['abi']}_{n}" for n in ABI)


def test_the_header_is_c_and_cplusplus_without_structs_by_value():
    design = codegen.load_design("builtin:pendulum")
    from codegen.daq.emit import daq_files
    from codegen.emit.render import generate

    files = daq_files(design, "float64", generate(design, "float64"))
    ctx = daq_context(design, "float64")
    header = files[ctx["abi_h"]].decode()
    assert 'extern "C"' in header
    body = header[header.index("/* BEGIN ABI */"):header.index("/* END ABI */")]
    assert "struct" not in body and "_t " not in body.replace("int32_t", "").replace("uint32_t", "")
