"""Section 6, firmware facts: the generated files and sizes, the equivalence verdict, the per-step cost.

* Files and sizes come from :func:`codegen.emit.render.generate` (the bytes
  ``codegen build`` writes) and its ``manifest.json`` (RAM of the state struct,
  const table bytes).
* The equivalence verdict is a *shortened* run of
  :func:`codegen.proof.equivalence.run_equivalence` made by this report (every
  scenario of ``codegen verify``, each run ``verify_duration_s`` long instead of
  60 s): steps compared and mismatches, compiled C against the Python reference
  of the target.
* The per-step cost: the work per step counted from the tables (shaper taps,
  biquad sections), measured by this report with the functions the scripts in
  ``benchmarks/`` use (shorter runs): ns per step on the host timed inside C
  (:func:`codegen.proof.bench.host_step_cost`), the dense-shaper ratio, and
  instructions per step on the target's Cortex-M part under QEMU
  (:func:`codegen.proof.cortex_m.measure_figures`) when the ARM toolchain is
  installed; where a figure cannot be measured, the section says why.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from codegen.numeric import FLOAT_TARGET_NAMES, numeric_target
from codegen.report.common import Figure
from codegen.report.paper import paper_reported

__all__ = ["FirmwareResult", "compute_firmware", "benchmark_scripts", "KNOWN_BENCHMARKS", "WANTED_FIGURES"]

KNOWN_BENCHMARKS = {
    "bench_simulator.py": ("simulator speed: one 30 s closed-loop run with the float64 Python reference, and a "
                           "1,000-plant batch (not the generated C's per-step cost)"),
    "bench_codegen.py": "generated C control step on the host against the dense shift-register shaper (ns/step)",
    "bench_targets.py": "instructions per step, flash, RAM and stack on emulated Cortex-M parts, and the dense "
                        "baseline",
}
"""Scripts of ``benchmarks/`` the report knows, and what they measure."""

WANTED_FIGURES = (
    ("c_step_ns_float32", "generated C control step on the host, float32, shaper on (ns/step)"),
    ("c_step_ns_float64", "generated C control step on the host, float64, shaper on (ns/step)"),
    ("dense_fir_ratio", "cost of a dense FIR shaper over the whole span against the generated step (-)"),
    ("cortex_m_instructions", "generated C control step on a Cortex-M under QEMU (instructions/step)"),
)
"""The per-step figures a firmware engineer asks for; each needs a benchmark script that measures it."""


def _file_kind(name: str, ctx: dict) -> str:
    if name == "manifest.json":
        return "manifest: render context, hashes, sizes"
    if name in (ctx.get("file_h"), ctx.get("file_c")):
        return "generated (const tables and glue)"
    if name.startswith("build."):
        return "build fragment (flags incl. -ffp-contract=off)"
    return "hand-written runtime (copied verbatim)"


def benchmark_scripts() -> tuple[Path | None, list[dict]]:
    """The ``benchmarks/`` folder of the source checkout (None when installed) and its scripts."""
    folder = Path(__file__).resolve().parents[2] / "benchmarks"   # codegen/report/firmware.py -> checkout
    if not folder.is_dir():
        return None, []
    out = []
    for p in sorted(folder.glob("*.py")):
        out.append({"script": f"benchmarks/{p.name}",
                    "measures": KNOWN_BENCHMARKS.get(p.name, "not interpreted by the report")})
    return folder, out


@dataclass
class FirmwareResult:
    """The firmware section.

    Attributes
    ----------
    target : str
    files : list of dict
        name, bytes, sha256, kind.
    sizes : dict
        ``state_bytes`` (RAM) and ``const_table_bytes`` from the manifest.
    work : dict
        Per-step work counted from the tables.
    equivalence : list of RunComparison
    verify_duration_s : float
        Length of each equivalence run (s).
    benchmarks_folder : str or None
        ``"benchmarks/"`` when the source checkout's folder is there, else None.
    benchmarks : list of dict
    file_bytes : dict
        name -> bytes of every generated file (written beside the page).
    """

    target: str
    files: list
    sizes: dict
    work: dict
    equivalence: list
    verify_duration_s: float
    benchmarks_folder: str | None
    benchmarks: list
    file_bytes: dict
    per_step: list

    @property
    def steps_compared(self) -> int:
        return sum(r.steps for r in self.equivalence)

    @property
    def mismatches(self) -> int:
        return sum(r.code_mismatches + r.force_mismatches + r.state_mismatches for r in self.equivalence)

    def per_step_figures(self) -> list[dict]:
        """Each wanted figure with its measured value and how it was measured, or why it is missing."""
        return list(self.per_step)

    def to_dict(self, q=None) -> dict:
        """The section's numbers; ``q`` (:class:`~codegen.report.quantities.Quantities`) names the plant input
        of the equivalence counts for a plant other than the pendulum (``<input>_mismatches``)."""
        runs = [r.to_dict() for r in self.equivalence]
        if q is not None and not q.paper:
            key = f"{q.input.name}_mismatches"
            runs = [{(key if k == "force_mismatches" else k): v for k, v in r.items()} for r in runs]
        return {
            "target": self.target,
            "files": self.files,
            "sizes": self.sizes,
            "work_per_step": self.work,
            "equivalence": {
                "source": f"shortened run made by this report: every scenario of `codegen verify`, "
                          f"{self.verify_duration_s:g} s each (verify uses 60 s)",
                "duration_per_run_s": self.verify_duration_s,
                "steps_compared": self.steps_compared, "mismatches": self.mismatches,
                "identical": self.mismatches == 0,
                "runs": runs,
            },
            "benchmarks": {"folder": self.benchmarks_folder, "scripts": self.benchmarks,
                           "per_step": self.per_step_figures()},
        }

    def plot(self, folder) -> list[Figure]:
        """No figure: the section is tables."""
        return []


def compute_firmware(design, sd, controllers, *, verify_duration_s: float) -> FirmwareResult:
    """Generate the target's files, count the work per step, run the shortened equivalence."""
    from codegen.proof.controllers import make_controller
    from codegen.emit.render import generate
    from codegen.tables import controller_tables
    from codegen.proof.equivalence import run_equivalence

    target = controllers.target
    tables = controller_tables(design)
    files = generate(design, target, tables)
    manifest = json.loads(files["manifest.json"])
    ctx = manifest["context"]
    rows = [{"name": n, "bytes": len(b), "sha256": hashlib.sha256(b).hexdigest(), "kind": _file_kind(n, ctx)}
            for n, b in sorted(files.items())]
    word = numeric_target(target, "target").word_bits // 8    # bytes per delay-line sample
    sh = tables.shaper
    work = {
        "prefilter_sections": len(tables.prefilter.sections),
        "controller_sections": len(tables.controller.sections),
        "biquad_multiply_adds": 5 * (len(tables.prefilter.sections) + len(tables.controller.sections)),
        "shaper_structure": sh.structure if sh else None,
        "shaper_taps": sh.taps if sh else 0,
        "shaper_update_every_control_steps": sh.decimation if sh else None,
        "shaper_delay_line_samples": sh.memory_samples if sh else 0,     # stored: both copies when mirrored
        "shaper_delay_line_bytes": sh.memory_samples * word if sh else 0,
        "sparse_taps": len(sd.discrete.taps), "cascade_taps": sum(len(s.taps) for s in sd.discrete_stages),
    }
    from codegen.report.quantities import is_paper_design

    paper_period = paper_reported("shaper_period_s")
    ratio = paper_period / sd.control_period_s
    if is_paper_design(design) and abs(ratio - round(ratio)) < 1e-9:
        sparse10, stages10 = sd.discretized(sd.grid_method, paper_period)
        n10 = sum(s.buffer_samples for s in stages10) if sd.structure == "cascade" else sparse10.buffer_samples
        work["delay_line_samples_at_10ms"] = n10
        work["delay_line_bytes_at_10ms"] = n10 * word
    runs = run_equivalence(design, lambda: make_controller(design, target=target), controllers.factory(design),
                           target, verify_duration_s)
    folder, scripts = benchmark_scripts()
    return FirmwareResult(target, rows, dict(manifest["sizes"]), work, runs, float(verify_duration_s),
                          "benchmarks/" if folder else None, scripts, dict(files), measure_per_step(design, target))


def measure_per_step(design, target: str, host_steps: int = 300_000, qemu_steps: int = 2000) -> list[dict]:
    """The WANTED_FIGURES, measured now (shorter runs than the benchmark scripts)."""
    import tempfile

    from codegen import targets
    from codegen.proof.cortex_m import measure_figures, measurement_trace, record_trace
    from codegen.proof.bench import host_step_cost

    what = dict(WANTED_FIGURES)
    host = {t: host_step_cost(design, t, host_steps) for t in FLOAT_TARGET_NAMES}
    src = (f"codegen.proof.bench.host_step_cost: {host_steps:,} steps timed inside C, best of 5 "
           "(benchmarks/bench_codegen.py)")
    out = [
        {"figure": "c_step_ns_float32", "what": what["c_step_ns_float32"],
         "value": host["float32"]["generated_ns_per_step"], "reason": "", "source": src},
        {"figure": "c_step_ns_float64", "what": what["c_step_ns_float64"],
         "value": host["float64"]["generated_ns_per_step"], "reason": "", "source": src},
        {"figure": "dense_fir_ratio", "what": what["dense_fir_ratio"],
         "value": host[target]["dense_over_generated"], "reason": "",
         "source": f"{src}; {target}, {host[target]['dense_registers']} dense registers"},
    ]
    ok, why = targets.toolchain_available()
    row: dict[str, Any] = {"figure": "cortex_m_instructions", "what": what["cortex_m_instructions"], "value": None,
                           "reason": why if not ok else "", "source": ""}
    if ok:
        machine = numeric_target(target, "target").parts[0]
        run = "square shaped" if design.shaper is not None else "square unshaped"
        trace = measurement_trace(record_trace(design, target, duration_s=max(4.0, qemu_steps / 1000 + 2),
                                               only=(run,)), run=run, steps=qemu_steps)
        with tempfile.TemporaryDirectory(prefix="report-qemu-") as tmp:
            fig = measure_figures(design, target, machine, "-O2", trace, Path(tmp))
        row["value"] = fig.instructions_per_step
        row["source"] = (f"codegen.proof.cortex_m.measure_figures: {machine} under QEMU -icount, -O2, mean over "
                         f"{qemu_steps:,} steps of a shaped square wave (instructions, not cycles; "
                         f"benchmarks/bench_targets.py)")
    out.append(row)
    return out
