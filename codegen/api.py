"""The Python API: the whole flow, from a design to proved C, as objects and free functions.

In python-control's style: a :class:`~codegen.design.Design` object, and functions that take it.
``import codegen`` gives them all (the package resolves them lazily, so the import is fast)::

    import control
    import codegen

    design = codegen.load_design("builtin:pendulum")           # a file, "builtin:NAME", or None
    result = codegen.synthesize(design)                         # the QFT engine's G and F
    design = codegen.with_controller(design, result.G, result.F)   # control.TransferFunction works too
    shaper = codegen.design_shaper(design)                      # the multi-mode input shaper
    tables = codegen.discretize(design)                         # G(z), F(z), the shaper's taps
    files = codegen.generate(design, "float32")                 # {file name: bytes}, in memory
    codegen.write_files(files, "out/pendulum/float32")          # atomic, with a manifest
    verdict = codegen.verify(design, "float32", duration_s=5)   # C against the Python reference
    run = codegen.simulate(design, "step", shaper=True)         # arrays and metrics

Errors are :class:`~codegen.errors.DesignError` (a bad design field or argument) and
:class:`~codegen.errors.BuildError` (a valid design that a target cannot hold), both
:class:`ValueError`; their lines name design fields or the arguments of these functions
(``duration_s: got -1, expected ...``), never command-line flags.
"""

from __future__ import annotations

import math
import numbers
import os
from dataclasses import dataclass, field
from pathlib import Path

from codegen.design import Design, load_design_text
from codegen.design import load_design as _load_design
from codegen.design.physics import MAX_SIMULATION_STEPS
from codegen.design.revise import revise
from codegen.design.toml_text import document_to_toml
from codegen.errors import DesignError, Problem
from codegen.lti import as_tf
from codegen.models.pendulum import VARIANTS
from codegen.numeric import NUMERIC_TARGETS, numeric_target

__all__ = [
    "load_design", "design_from_text", "make_design", "with_controller", "design_text",
    "synthesize", "check_qft", "design_shaper", "scheduled_shaper", "discretize", "generate", "write_files", "build",
    "measure", "verify", "VerifyResult", "simulate", "study", "daq_run", "daq_library", "load_trace", "identify",
    "write_identified_modes", "design_report",
    "NUMERIC_TARGETS",
]



# ------------------------------------------------------------------ designs
def load_design(path: str | os.PathLike | None = None) -> Design:
    """A design from a design file (TOML), ``"builtin:NAME"``, or the built-in paper design (None).

    Examples
    --------
    >>> import codegen
    >>> codegen.load_design("builtin:qft_example").qft.plant.names
    ['K', 'Tm', 'Te']
    """
    if path is not None and not isinstance(path, (str, os.PathLike)):
        raise DesignError(Problem("design", path, "a design file path, 'builtin:NAME' or None", argument=True))
    return _load_design(os.fspath(path) if path is not None else None)


def design_from_text(text: str | bytes, source: str = "<string>") -> Design:
    """A design from the text of a design file (TOML).

    Parameters
    ----------
    text : str or bytes
        The whole file.
    source : str
        What to call it in errors and in the generated files' provenance.

    Examples
    --------
    >>> import codegen
    >>> text = codegen.design_text(codegen.load_design("builtin:qft_example"))
    >>> codegen.design_from_text(text).name
    'qft_dc_motor'
    """
    if not isinstance(text, (str, bytes, bytearray)):
        raise DesignError(Problem("text", text, "the design file's text (str or bytes)", argument=True))
    if not isinstance(source, str):
        raise DesignError(Problem("source", source, "a string", argument=True))
    data = text.encode("utf-8") if isinstance(text, str) else bytes(text)
    return load_design_text(data, source)


def make_design(name: str | None = None, *, base: Design | None = None, description: str | None = None,
                **sections) -> Design:
    """A design from keyword arguments, validated exactly like a design file.

    Parameters
    ----------
    name : str, optional
        The design's name (C prefix and folder); required without ``base``.
    base : Design, optional
        Start from this design's document; the keywords replace whole sections of it.
    description : str, optional
    **sections : dict, or a transfer function for ``controller`` and ``prefilter``
        Design-file sections by name (``plant``, ``controller``, ``prefilter``, ``sampling``,
        ``sensor``, ``actuator``, ``limits``, ``simulation``, ``qft``, ``shaper``, ``fixed_point``),
        each as the table it is in a design file. ``controller`` and ``prefilter`` also take a
        ``control.TransferFunction``, a ``control.StateSpace``, a :class:`~codegen.lti.TF` or a
        ``(num, den)`` pair, and such objects may stand for any transfer-function table inside a
        section (``qft={"plant": control.ss(...), ...}``). ``None`` removes a section.

    Returns
    -------
    Design
        Its ``sha256`` is the hash of the TOML text :func:`design_text` gives, so the generated C's
        provenance is reproducible.

    Examples
    --------
    >>> import control, codegen
    >>> base = codegen.load_design("builtin:pendulum")
    >>> d = codegen.make_design("crane_b", base=base, controller=control.tf([2000.0, 3200.0], [1.0, 47.0, 510.0]))
    >>> d.name, d.controller.order
    ('crane_b', 2)
    """
    # revise names the source "<python>", not the base file: the C's provenance must not claim that file's hash
    return revise(base, name=name, description=description, sections=sections)


def with_controller(design: Design, controller=None, prefilter=None) -> Design:
    """The same design with another G(s) and/or F(s) (validated again, loop stability included).

    Parameters
    ----------
    design : Design
    controller, prefilter : control.TransferFunction, control.StateSpace, TF or (num, den), optional
        None keeps the design's own.
    """
    _design(design)
    sections = {}
    if controller is not None:
        sections["controller"] = controller
    if prefilter is not None:
        sections["prefilter"] = prefilter
    return make_design(base=design, **sections)


def design_text(design: Design) -> str:
    """The design as design-file text (TOML), comments dropped; :func:`design_from_text` reads it back."""
    return document_to_toml(_design(design).document)


# ------------------------------------------------------------------ design stages
def _design(design, name: str = "design") -> Design:
    if not isinstance(design, Design):
        raise DesignError(Problem(name, design, "a codegen.Design (codegen.load_design, make_design, ...)",
                                  argument=True))
    return design


def _need(design: Design, section: str, what: str):
    value = getattr(_design(design), section)
    if value is None:
        raise DesignError(Problem(section, Problem.MISSING, f"a [{section}] table ({what})"))
    return value


def synthesize(design: Design, *, seed: int | None = None):
    """The QFT engine's controller G and prefilter F for the design's [qft] problem.

    Parameters
    ----------
    design : Design
        With a ``[qft]`` table (its ``[qft.synthesis]`` settings: structure, seed, rounds).
    seed : int, optional
        Overrides ``qft.synthesis.seed`` (the synthesis is deterministic for a seed).

    Returns
    -------
    codegen.qft.SynthesisResult
        ``.G`` and ``.F`` (:class:`~codegen.lti.TF`, ``.to_control()`` for python-control), the dense
        check ``.check`` and the high-frequency gain.

    Raises
    ------
    DesignError
        No ``[qft]`` table, or a bad ``seed``.
    codegen.qft.SynthesisError
        (a :class:`codegen.errors.VerdictError`) The structure admits no controller: one line
        ``qft.synthesis: got ..., expected ...`` saying why.
    """
    from codegen.qft import synthesize as _synthesize

    problem = _need(design, "qft", "the QFT problem to synthesize for")
    if seed is not None and not (_whole(seed) and 0 <= int(seed) < 2**32):
        raise DesignError(Problem("seed", seed, "a whole number from 0 to 2**32 - 1", argument=True))
    return _synthesize(problem, seed=None if seed is None else int(seed))


def check_qft(design: Design, controller=None, prefilter=None):
    """Every QFT spec of the design checked densely for G and F (the design's own by default).

    ``controller`` and ``prefilter`` take anything :func:`codegen.lti.as_tf` does.
    """
    from codegen.qft import check_design

    problem = _need(design, "qft", "the QFT problem to check against")
    G = controller if controller is not None else _need(design, "controller", "G(s) to check")
    F = prefilter if prefilter is not None else design.prefilter
    return check_design(problem, as_tf(G, "controller"), None if F is None else as_tf(F, "prefilter"))


def design_shaper(design: Design):
    """The design's input shaper (impulses, their grid, the streaming stages); see :mod:`codegen.shaper`."""
    from codegen.shaper import design_shaper as _design_shaper

    _need(design, "shaper", "the input shaper's settings")
    return _design_shaper(design)


def scheduled_shaper(design: Design):
    """The shapers of a design with ``[shaper.schedule]``, one per grid value of the scheduled parameter:
    :class:`codegen.shaper.schedule.ScheduledShaper` (``.values``, ``.designs``, ``.point_for(value)``: the
    grid point to pass to the C's ``set_shaper_point``). Its residual vibration over the parameter's range,
    beside fixed shapers: :func:`codegen.shaper.schedule.schedule_vibration`.

    >>> import codegen
    >>> sched = codegen.scheduled_shaper(codegen.load_design("builtin:gantry_crane"))
    >>> sched.parameter, sched.values, sched.point_for(0.66)
    ('L', (0.4, 0.5, 0.6, 0.7, 0.8), 3)
    """
    from codegen.shaper.schedule import scheduled_shaper as _scheduled

    _need(design, "shaper", "the input shaper's settings")
    sched = _scheduled(design)
    if sched is None:
        raise DesignError(Problem("shaper.schedule", Problem.MISSING,
                                  "a [shaper.schedule] table naming the parameter the shaper follows"))
    return sched


def discretize(design: Design):
    """G(z), F(z) as second-order sections and the shaper's taps: :class:`codegen.tables.ControllerTables`."""
    from codegen.tables import controller_tables

    if _design(design).plant_model is None:
        raise DesignError(Problem("plant", Problem.MISSING,
                                  "a [plant] table (the hardware the controller is discretized for)"))
    _need(design, "controller", "G(s) to discretize")
    return controller_tables(design)


# ------------------------------------------------------------------ C
def generate(design: Design, target: str, *, compliance: dict | None = None) -> dict[str, bytes]:
    """Every file of the target's folder, in memory: ``{file name: bytes}``, manifest included.

    Parameters
    ----------
    design : Design
    target : {"float32", "float64", "q31", "q15"}
        A numeric target (:data:`codegen.numeric.NUMERIC_TARGETS`).
    compliance : dict, optional
        A compliance sheet measured by :func:`measure` for this design and target: written into
        the header's comment and ``manifest.json`` (the code is the same with or without it).

    Examples
    --------
    >>> import codegen
    >>> files = codegen.generate(codegen.load_design(), "q15")
    >>> sorted(n for n in files if n.endswith(".h"))
    ['cg_runtime.h', 'pendulum_q15.h']
    """
    from codegen.emit.render import generate as _generate
    from codegen.emit.writer import with_manifest

    t = numeric_target(target, "target")
    if _design(design).plant_model is None:
        raise DesignError(Problem("plant", Problem.MISSING, "a [plant] table (the hardware the C is generated for)"))
    files = _generate(design, t.name, compliance=compliance)     # checks the sheet's shape and RAM
    if compliance is not None:
        from codegen.proof.compliance import check_sheet_parts

        check_sheet_parts(compliance, t.name)
    return with_manifest(files)


def write_files(files: dict[str, bytes], folder, *, force: bool = False) -> bool:
    """Make ``folder`` hold exactly ``files`` (atomic swap; returns False when it already did).

    A folder with files codegen did not write, or edited since, is refused unless ``force``
    (then files of the same names are replaced and the others left alone; nothing is deleted).
    """
    from codegen.emit.writer import MANIFEST, check_name, write_tree

    if not (isinstance(files, dict) and all(isinstance(k, str) and isinstance(v, bytes) for k, v in files.items())):
        raise DesignError(Problem("files", f"a {type(files).__name__}",
                                  "{file name: bytes} (what codegen.generate returns)", argument=True))
    files = {k: v for k, v in files.items() if k != MANIFEST}      # the writer makes the manifest
    for name in files:
        try:
            check_name(name)
        except ValueError:
            raise DesignError(Problem("files", name, "plain relative file names (no '..', no absolute path)",
                                      argument=True)) from None
    return write_tree(_path(folder, "folder"), files, force=force)


def _path(value, name: str) -> Path:
    if not isinstance(value, (str, os.PathLike)) or value == "":
        raise DesignError(Problem(name, value, "a folder path (str or os.PathLike)", argument=True))
    return Path(value)


def build(design: Design, target: str, out="generated", *, force: bool = False, measure: bool = False) -> Path:
    """Generate and write ``out/<design>/<target>/``; returns the folder.

    With ``measure=True`` the folder also carries the compliance sheet (:func:`measure`, which
    needs the ARM toolchain and QEMU) in its header and manifest."""
    from codegen.emit.writer import check_destination

    folder = _path(out, "out") / _design(design).name / numeric_target(target, "target").name
    if not isinstance(measure, bool):
        raise DesignError(Problem("measure", measure, "True or False", argument=True))
    if measure:
        check_destination(folder, force=force, option="out")   # refuse before the measurement's seconds
    sheet = _measure(design, target) if measure else None
    write_files(generate(design, target, compliance=sheet), folder, force=force)
    return folder


def measure(design: Design, target: str, *, opts: tuple[str, ...] = ("-O2", "-Os"), steps: int = 5000) -> dict:
    """The compliance sheet of the generated C on every emulated Cortex-M part of ``target``.

    Instructions per control step (QEMU ``-icount``, mean, min and max over ``steps`` steps of a
    recorded closed-loop run), stack of ``step``, flash, const and RAM per part and optimization
    level, the toolchain's version lines, and the MISRA C:2012 required-rule findings outside
    the shipped deviation record where cppcheck runs (:mod:`codegen.proof.compliance`). Plain
    data: pass it to :func:`generate` (``compliance=``) or see ``codegen build --measure``.

    Raises
    ------
    DesignError
        ``opts`` or ``steps`` out of range, or a design without a plant to record the run on.
    ToolchainError
        The ARM toolchain or QEMU is missing.
    """
    return _measure(design, target, opts, steps)


def _measure(design: Design, target: str, opts=("-O2", "-Os"), steps: int = 5000) -> dict:
    from codegen.emit.compliance import SHEET_OPTS, SHEET_STEPS_RANGE
    from codegen.proof.compliance import compliance_sheet

    t = numeric_target(target, "target")
    _design(design)
    problems: list[Problem] = []
    lo, hi = SHEET_STEPS_RANGE
    if not isinstance(opts, (tuple, list)) or not opts or any(o not in SHEET_OPTS for o in opts):
        problems.append(Problem("opts", opts, "one or more of '-O2', '-Os'", argument=True))
    if isinstance(steps, bool) or not isinstance(steps, int) or not lo <= steps <= hi:
        problems.append(Problem("steps", steps, f"an integer from {lo} to {hi} (control steps)", argument=True))
    if design.plant_model is None:
        problems.append(Problem("plant", Problem.MISSING,
                                "a [plant] table (the measurement records a closed-loop run)"))
    elif design.controller is None:
        problems.append(Problem("controller", Problem.MISSING, "a [controller] table (the measurement records a "
                                                               "closed-loop run)"))
    if problems:
        raise DesignError(problems)
    return compliance_sheet(design, t.name, opts=tuple(opts), steps=steps)


@dataclass(frozen=True)
class VerifyResult:
    """The verdict of :func:`verify`.

    Attributes
    ----------
    target : str
    on : {"host", "qemu"}
    steps_compared : int
        Control steps compared over all runs (and parts and optimization levels on QEMU).
    mismatches : int
        Steps whose output (DAC code, force bits or state) differ.
    runs : list
        One comparison per run (:class:`codegen.proof.equivalence.RunComparison`, or
        :class:`codegen.proof.cortex_m.TargetRun` on QEMU), each with ``to_dict()``.
    """

    target: str
    on: str
    steps_compared: int
    mismatches: int
    runs: list = field(default_factory=list, repr=False)

    @property
    def identical(self) -> bool:
        return self.mismatches == 0

    def to_dict(self) -> dict:
        return {"target": self.target, "on": self.on, "steps_compared": self.steps_compared,
                "mismatches": self.mismatches, "identical": self.identical,
                "runs": [r.to_dict() for r in self.runs]}


def verify(design: Design, target: str, *, duration_s: float = 60.0, on: str = "host",
           opts: tuple[str, ...] = ("-O2", "-Os"), progress=None, anti_windup: str | None = None) -> VerifyResult:
    """Prove the generated C bit for bit equal to the Python reference, in closed loop.

    Parameters
    ----------
    design : Design
    target : {"float32", "float64", "q31", "q15"}
    duration_s : float
        Length of each closed-loop run (s), > 0 and <= 3600.
    on : {"host", "qemu"}
        The C compiled for this machine through cffi, both driving the nonlinear plant; or the
        traces of those runs replayed on the emulated Cortex-M parts of the target (and on a host
        build of the same sources).
    opts : tuple of str
        QEMU only: optimization levels of the image.
    progress : callable, optional
        Called with each run's comparison as it finishes.
    anti_windup : {"none", "clamp", "back_calculation"}, optional
        Replaces the design's ``[controller] anti_windup`` for this proof (default: the design's).
        A design whose G has an integrator under an anti-windup also runs a step across the
        reference range that saturates the command (:func:`codegen.proof.equivalence.equivalence_runs`).
    """
    t = numeric_target(target, "target")
    _design(design)
    problems: list[Problem] = []
    design = _anti_windup_override(design, anti_windup, problems)
    if progress is not None and not callable(progress):
        problems.append(Problem("progress", progress, "a function of one argument, or None", argument=True))
    if not (_finite(duration_s) and 0 < duration_s <= 3600):
        problems.append(Problem("duration_s", duration_s, "a number > 0 and <= 3600 (s)", argument=True))
    if on not in ("host", "qemu"):
        problems.append(Problem("on", on, "'host' or 'qemu'", argument=True))
    if on == "qemu" and (not opts or any(o not in ("-O2", "-Os") for o in opts)):
        problems.append(Problem("opts", opts, "one or more of '-O2', '-Os'", argument=True))
    if design.plant_model is None or design.controller is None:
        problems.append(Problem("plant", Problem.MISSING, "a [plant] and a [controller] table (verify needs a plant)"))
    if problems:
        raise DesignError(problems)
    if on == "host":
        from codegen.proof.controllers import c_controller_factory, make_controller
        from codegen.proof.equivalence import run_equivalence

        make_c = c_controller_factory(design, t.name)
        runs = run_equivalence(design, lambda: make_controller(design, target=t.name), make_c, t.name, duration_s,
                               progress)
        return VerifyResult(t.name, "host", sum(r.steps for r in runs),
                            sum(r.code_mismatches + r.force_mismatches + r.state_mismatches for r in runs), runs)
    import tempfile

    from codegen import targets
    from codegen.errors import ToolchainError
    from codegen.proof.cortex_m import TargetRun, record_trace, replay_reference, run_on_target

    ok, why = targets.toolchain_available()
    if not ok:
        raise ToolchainError(why)
    trace = record_trace(design, t.name, duration_s)
    expected = replay_reference(design, trace)
    qemu_runs: list[TargetRun] = []
    with tempfile.TemporaryDirectory(prefix="codegen-qemu-") as tmp:
        for part in t.parts:
            for opt in opts:
                r = run_on_target(design, t.name, part, opt, trace, expected, Path(tmp) / f"{part}{opt}")
                qemu_runs.append(r)
                if progress is not None:
                    progress(r)
    return VerifyResult(t.name, "qemu", sum(r.steps for r in qemu_runs),
                        sum(r.mismatches_vs_reference + r.mismatches_vs_host for r in qemu_runs), qemu_runs)


# ------------------------------------------------------------------ closed loop
def simulate(design: Design, scenario: str = "step", *, shaper: bool = False, controller: str = "reference",
             target: str = "float64", duration_s: float | None = None, amplitude_m: float | None = None,
             variant: str | None = None, anti_windup: str | None = None):
    """Run the closed loop on the nonlinear plant.

    Parameters
    ----------
    design : Design
    scenario : {"step", "square", "operator"}
    shaper : bool
        Drive the loop with the shaped reference (needs a [shaper] table).
    controller : {"reference", "c"}
        The Python reference, or the generated C compiled through cffi.
    target : {"float32", "float64", "q31", "q15"}
    duration_s, amplitude_m : float, optional
        Length of the run (s) and reference amplitude (m); default the design's [simulation].
    variant : {"paper", "relative"}, optional
        Plant model variant; default the design's.
    anti_windup : {"none", "clamp", "back_calculation"}, optional
        Replaces the design's ``[controller] anti_windup`` for this run, to compare a saturating
        run (a large ``amplitude_m``) with and without it; default the design's.

    Returns
    -------
    firmware_sim.harness.SimResult
        Arrays (``t``, ``states``, ``payload_m``, ``force_n``, ``codes``, ...), ``metrics`` and
        ``summary()`` (settling time, overshoot, peak force), ``plot(path)``.

    Examples
    --------
    >>> import codegen
    >>> run = codegen.simulate(codegen.load_design(), "step", shaper=True, duration_s=5.0)
    >>> run.t.shape, round(run.summary()["max_abs_u"], 3) > 0
    ((5000,), True)
    """
    from codegen.proof.controllers import KINDS, make_controller
    from firmware_sim.harness import simulate as _simulate
    from firmware_sim.scenarios import SCENARIOS, make_scenario

    t = numeric_target(target, "target")
    _design(design)
    problems: list[Problem] = []
    design = _anti_windup_override(design, anti_windup, problems)
    if not _is_bool(shaper):
        problems.append(Problem("shaper", shaper, "True or False", argument=True))
    if scenario not in SCENARIOS:
        problems.append(Problem("scenario", scenario, f"one of {', '.join(SCENARIOS)}", argument=True))
    if controller not in KINDS:
        problems.append(Problem("controller", controller, f"one of {', '.join(KINDS)}", argument=True))
    if variant is not None and variant not in VARIANTS:
        problems.append(Problem("variant", variant, f"one of {', '.join(VARIANTS)}", argument=True))
    _check_amplitude(design, amplitude_m, "amplitude_m", problems)
    if design.plant_model is not None and design.signals is not None:
        period = design.sampling.control_period_s
        longest = MAX_SIMULATION_STEPS * period
        if duration_s is not None and not (_finite(duration_s) and 0 < duration_s <= longest):
            problems.append(Problem("duration_s", duration_s,
                                    f"a number > 0 and <= {longest:g} (s: at most {MAX_SIMULATION_STEPS} control "
                                    f"periods of {period:g} s)", argument=True))
    if design.plant_model is None or design.controller is None:
        problems.append(Problem("plant", Problem.MISSING,
                                "a [plant] and a [controller] table (simulate needs a plant)"))
    if shaper and design.shaper is None:
        problems.append(Problem("shaper", Problem.MISSING, "a [shaper] table in the design (to shape the reference)"))
    if problems:
        raise DesignError(problems)
    sim = design.simulation
    sc = make_scenario(scenario, period_s=design.sampling.control_period_s, duration_s=duration_s or sim.duration_s,
                       amplitude_m=amplitude_m or sim.amplitude, square_period_s=sim.square_period_s)
    return _simulate(design, make_controller(design, kind=controller, target=t.name), sc, shaper=shaper,
                     variant=variant)


def _anti_windup_override(design: Design, mode: str | None, problems: list) -> Design:
    """``design`` with its anti-windup replaced by ``mode`` (None: unchanged); a bad mode is a problem."""
    from codegen.design.antiwindup import ANTI_WINDUP_MODES, with_anti_windup

    if mode is None:
        return design
    if mode not in ANTI_WINDUP_MODES:
        problems.append(Problem("anti_windup", mode, f"one of {', '.join(ANTI_WINDUP_MODES)}", argument=True))
        return design
    return with_anti_windup(design, mode)


def _check_amplitude(design: Design, amplitude, name: str, problems: list) -> None:
    """A reference amplitude (measured units) must lie inside the design's reference range; a problem named
    ``name`` when it does not (None: the design's own, not checked)."""
    if amplitude is None or design.plant_model is None or design.signals is None:
        return
    ref = design.limits.reference_range
    reach = max(-ref[0], ref[1])
    if not (_finite(amplitude) and 0 < amplitude <= reach):
        problems.append(Problem(name, amplitude, f"a number > 0 and <= {reach:g} ({design.signals.measured.unit}, "
                                                 "inside limits.reference_range)", argument=True))


def _finite(v: object) -> bool:
    """A real number (numpy's too), not a bool, finite."""
    return isinstance(v, numbers.Real) and not _is_bool(v) and math.isfinite(float(v))


def _whole(v: object) -> bool:
    """An integer (numpy's too), not a bool."""
    return isinstance(v, numbers.Integral) and not _is_bool(v)


def _is_bool(v: object) -> bool:
    return isinstance(v, bool)


def study(design: Design, samples: int, *, params: dict[str, str] | None = None, shapers=("none", "design"),
          seed: int = 0, scheduler: str = "processes", workers: int = 2, duration_s: float | None = None,
          out=None, resume: bool = False, chunk_runs: int | None = None, progress=None):
    """A robustness study: ``samples`` plants drawn over the design's uncertain quantities, each run in closed
    loop on the nonlinear plant (a step of the design's amplitude) for every shaper case.

    Parameters
    ----------
    design : Design
    samples : int
        Random draws (per grid point when an axis is a ``grid(k)``).
    params : dict, optional
        Quantity name -> distribution: ``uniform`` (the default, over its declared range), ``uniform(a, b)``,
        ``normal(mean, std)`` (truncated to the range), ``grid(k)`` or a number. The quantities are the
        uncertain parameters (the pendulum's: ``mp`` in kg and Eq 8's factors ``k_M``, ``k_c``).
    shapers : sequence of str
        ``none`` (unshaped), ``design`` (the design's shaper) or shaper types (``zv``, ``ei``, ...).
    seed : int
    scheduler : str
        ``processes`` (local processes), ``local`` (a Dask LocalCluster) or a Dask scheduler address
        ``tcp://HOST:PORT``; the rows are the same whichever runs them.
    workers : int
        Local processes or LocalCluster workers.
    duration_s : float, optional
        Length of each run (s); default the design's ``[simulation] duration_s``.
    out : path, optional
        Write one row per run to this ``.csv`` or ``.parquet`` file; finished chunks are kept beside it
        (``OUT.parts/``) until the table is whole.
    resume : bool
        Keep the finished chunks of an interrupted run of the same study at ``out``.
    chunk_runs : int, optional
        Runs per task (default measured here for about a second per task).
    progress : file, optional
        Where a progress bar is drawn.

    Returns
    -------
    codegen.studies.StudyResult
        ``rows()``, ``summary()`` (median, 5 %/95 % quantiles per case and metric), ``metrics`` (cases x runs x
        4 array), ``plan.values`` (runs x quantities).

    Examples
    --------
    >>> import codegen
    >>> r = codegen.study(codegen.load_design(), 4, duration_s=2.0, workers=1)
    >>> r.cases, r.metrics.shape
    (('none', 'design'), (2, 4, 4))
    """
    from codegen.studies import run_study

    return run_study(_design(design), samples, params=params, shapers=tuple(shapers), seed=seed,
                     scheduler=scheduler, workers=workers, duration_s=duration_s, out=out, resume=resume,
                     chunk_runs=chunk_runs, progress=progress)


MAX_DAQ_DURATION_S = 86400.0     # s: a day of real time at most (and the record's 1e7 periods)


def daq_run(design: Design, *, backend: str = "sim", target: str = "float64", scenario: str = "square",
            duration_s: float | None = None, amplitude: float | None = None, shaper: bool | None = None,
            priority: int | None = None, cpu: int | None = None, load_ns: int = 0, device: str | None = None) -> dict:
    """Run the design's generated real-time loop (the Linux DAQ target) for a scenario, in real time.

    Parameters
    ----------
    design : Design
    backend : {"sim", "comedi"}
        ``sim``: the nonlinear plant simulator in this process, one sample per period through shared
        memory; ``comedi``: a DAQ card through libcomedi (``[daq.comedi]`` names its channels).
    target : {"float32", "float64"}
    scenario : {"step", "square", "operator"}
        The reference (the design's ``[simulation]`` amplitude and square period).
    duration_s : float, optional
        Seconds of real time; default the design's ``[simulation] duration_s``.
    amplitude : float, optional
        Reference amplitude (measured units); default the design's.
    shaper : bool, optional
        Drive the loop with the shaped reference; default: when the design has a shaper.
    priority : int, optional
        SCHED_FIFO priority 1..99 (0: the default scheduler); default ``[daq] priority``.
    cpu : int, optional
        CPU to pin the loop to (-1: none); default ``[daq] cpu``.
    load_ns : int
        Busy time added to every period (ns): a period the machine cannot hold, to see misses counted.
    device : str, optional
        comedi: the device file; default ``[daq.comedi] device``.

    Returns
    -------
    dict
        ``periods``, ``deadline_misses``, ``latency_us``/``compute_us``/``io_us`` (``min``, ``p50``,
        ``p99``, ``max``), ``mismatches`` (the record replayed through the Python reference: periods
        whose code, command, status or direction differ), ``encoder_jumps``, ``scheduler``,
        ``memory_locked``, ``stopped_by``, ``delay`` (what the timing would do on hardware) and, on the
        sim backend, ``closed_loop``: the run against ``simulate``'s with the Python reference.

    Examples
    --------
    >>> import codegen
    >>> r = codegen.daq_run(codegen.load_design(), duration_s=0.5)   # doctest: +SKIP
    >>> r["mismatches"], r["closed_loop"]["identical_to_simulate"]   # doctest: +SKIP
    (0, True)
    """
    from codegen.daq.emit import DAQ_TARGETS
    from codegen.daq.run import BACKENDS, run_daq
    from firmware_sim.scenarios import SCENARIOS

    _design(design)
    problems: list[Problem] = []
    if backend not in BACKENDS:
        problems.append(Problem("backend", backend, f"one of {', '.join(BACKENDS)}", argument=True))
    if target not in DAQ_TARGETS:
        problems.append(Problem("target", target, f"one of {', '.join(DAQ_TARGETS)} (the DAQ target's float "
                                                  "controllers)", argument=True))
    if scenario not in SCENARIOS:
        problems.append(Problem("scenario", scenario, f"one of {', '.join(SCENARIOS)}", argument=True))
    from codegen.daq.record import MAX_RECORD_PERIODS

    longest = min(MAX_DAQ_DURATION_S, (MAX_RECORD_PERIODS - 1) * design.sampling.control_period_s)
    if duration_s is not None and not (_finite(duration_s) and 0 < duration_s <= longest):
        problems.append(Problem("duration_s", duration_s, f"a number > 0 and <= {longest:.10g} (s: the loop records "
                                                          f"at most {MAX_RECORD_PERIODS - 1} periods)", argument=True))
    _check_amplitude(design, amplitude, "amplitude", problems)
    if shaper is not None and not _is_bool(shaper):
        problems.append(Problem("shaper", shaper, "True, False or None", argument=True))
    if shaper and design.shaper is None:
        problems.append(Problem("shaper", Problem.MISSING, "a [shaper] table in the design (to shape the reference)"))
    if priority is not None and not (_whole(priority) and 0 <= priority <= 99):
        problems.append(Problem("priority", priority, "an integer 0..99 (0: the default scheduler)", argument=True))
    from codegen.design.daq_section import MAX_CPU

    if cpu is not None and not (_whole(cpu) and -1 <= cpu <= MAX_CPU):
        problems.append(Problem("cpu", cpu, f"an integer -1..{MAX_CPU} (-1: not pinned)", argument=True))
    if not (_whole(load_ns) and 0 <= load_ns <= 1_000_000_000):
        problems.append(Problem("load_ns", load_ns, "an integer 0..1000000000 (ns)", argument=True))
    if device is not None and backend != "comedi":
        problems.append(Problem("device", device, "no device for the sim backend", argument=True))
    if design.plant_model is None or design.controller is None:
        problems.append(Problem("plant", Problem.MISSING, "a [plant] and a [controller] table (the loop runs "
                                                          "the design's controller)"))
    if problems:
        raise DesignError(problems)
    return run_daq(design, backend=backend, target=target, scenario=scenario, duration_s=duration_s,
                   amplitude=amplitude, shaper=shaper, priority=priority, cpu=cpu, load_ns=int(load_ns),
                   device=device)


def daq_library(design: Design, target: str = "float64") -> Path:
    """The design's controller built as a shared library with the flat C ABI (``<name>_<sfx>_abi.h``).

    Built once per content in the build cache; load it with :mod:`ctypes` (see
    :func:`codegen.daq.abi.load_abi`) or from LabVIEW's Call Library Function Node.
    """
    from codegen.daq.build import build_daq
    from codegen.daq.emit import daq_folder

    return build_daq(*daq_folder(_design(design), target), "library")


def load_trace(path, *, time: str | None = None, input: str | None = None, outputs=None):
    """A recorded trace from a CSV file (a header row; ``time`` default the first column, ``input`` the second,
    ``outputs`` every other), validated (:func:`codegen.sysid.read_trace`): a :class:`codegen.sysid.Trace`."""
    from codegen.sysid import read_trace

    return read_trace(_path(path, "trace"), time=time, input=input, outputs=outputs)


def identify(design: Design, trace, *, time: str | None = None, input: str | None = None, outputs=None,
             max_frequency_rad_s: float | None = None, memory_s: float | None = None):
    """The lightly damped modes of a recorded trace (:mod:`codegen.sysid`).

    Parameters
    ----------
    design : Design
        Gives the defaults: the highest frequency of interest is twice the highest mode of the design's
        shaper (its computed or explicit modes), the impulse-response memory four decay times of its
        slowest-decaying mode (at least 2 s, at most the record over 3.5).
    trace : path or codegen.sysid.Trace
        A CSV file (a header row; ``time`` default the first column, ``input`` the second, ``outputs``
        every other) or a trace built with :func:`codegen.sysid.trace_from_arrays`.
    max_frequency_rad_s, memory_s : float, optional
        Override the defaults (rad/s, s).

    Returns
    -------
    codegen.sysid.Identification
        ``modes`` (``wn_rad_s``, ``zeta``, ``wn_std``, ``zeta_std``, ``energy``) and ``fit``; ``to_dict()``.
    """
    from codegen.sysid import Trace, identify_modes

    design = _design(design)
    tr = trace if isinstance(trace, Trace) else load_trace(trace, time=time, input=input, outputs=outputs)
    # The design's modes only give defaults: a design without computable modes can still be identified.
    needs_default = max_frequency_rad_s is None or memory_s is None
    modes = design_shaper(design).modes if design.shaper is not None and needs_default else ()
    problems = []
    if max_frequency_rad_s is None:
        if not modes:
            problems.append(Problem("max_frequency_rad_s", Problem.MISSING, "a frequency in rad/s (the design has "
                                                                             "no [shaper] modes to take it from)",
                                    argument=True))
        else:
            max_frequency_rad_s = 2.0 * max(m.wn for m in modes)
    elif not (_finite(max_frequency_rad_s) and max_frequency_rad_s > 0):
        problems.append(Problem("max_frequency_rad_s", max_frequency_rad_s, "a number > 0 (rad/s)", argument=True))
    if memory_s is None:
        slowest = min((m.zeta * m.wn for m in modes if m.zeta > 0), default=None)
        memory_s = min(max(4.0 / slowest if slowest else 10.0, 2.0), tr.duration_s / 3.5)
    elif not (_finite(memory_s) and 0 < memory_s <= tr.duration_s / 3):
        problems.append(Problem("memory_s", memory_s, f"a number > 0 and <= {tr.duration_s / 3:.4g} (s: a third "
                                                      f"of the record)", argument=True))
    if problems or max_frequency_rad_s is None:
        raise DesignError(problems)
    return identify_modes(tr, max_frequency_rad_s=float(max_frequency_rad_s), memory_s=float(memory_s))


def write_identified_modes(path, identification, *, min_energy: float = 0.0) -> Path:
    """Put the modes of ``identification`` (:func:`identify`) carrying at least ``min_energy`` of the vibration
    into the design file at ``path`` as ``mode_source = "identified"`` with the trace's SHA-256; every other
    line of the file stays as it was. The new text is validated as a design before it replaces the file
    (atomically, its permissions kept). Returns the path."""
    import stat
    import tempfile

    from codegen.design import load_design_text
    from codegen.design.identified import with_identified_modes
    from codegen.errors import VerdictError
    from codegen.fileio import read_at_most
    from codegen.fsfaults import fs_problem

    if isinstance(path, str) and path.startswith("builtin:") or path is None:
        raise DesignError([Problem("design", path if path is not None else "builtin:pendulum",
                                   "a design file path to write the modes into (a built-in design is not "
                                   "written: copy it first with codegen new)", argument=True)])
    p = _path(path, "design").resolve()         # a link is followed: the file it names is the one rewritten
    modes = [m for m in identification.modes if m.energy >= min_energy]
    if not modes:
        raise VerdictError("modes: got none identified, expected at least one mode to write into the design")
    sha = identification.fit.get("trace_sha256") or ""
    if len(sha) != 64:
        raise DesignError([Problem("trace", "arrays", "a trace read from a file (its SHA-256 is the modes' "
                                                      "provenance)", argument=True)])
    try:
        st = os.stat(p)
        if not stat.S_ISREG(st.st_mode):
            raise DesignError([fs_problem(p, "not a regular file", "a design file (given as design)")])
        fd = os.open(p, os.O_RDONLY)
        try:
            data = read_at_most(fd, 1 << 20)
        finally:
            os.close(fd)
        if data is None:
            raise DesignError([fs_problem(p, "a file over 1 MiB", "a design file (given as design)")])
        new = with_identified_modes(data.decode("utf-8"), modes, sha, path="design").encode()
        load_design_text(new, str(p))          # the new file must be a valid design, or nothing is written
        fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(new)
                f.flush()
                os.fsync(f.fileno())
            os.chmod(tmp, stat.S_IMODE(st.st_mode))
            os.replace(tmp, p)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    except OSError as exc:
        raise DesignError([fs_problem(p, exc, "a design file codegen can read and replace (given as design)")]) \
            from None
    except UnicodeDecodeError:
        raise DesignError([Problem("design", str(p), "a UTF-8 design file", argument=True)]) from None
    return p


def design_report(design: Design, *, loop_shape: str = "file", plot_dir=None) -> dict:
    """The report ``codegen design --json`` prints (plant, QFT, modes, shaper, discretization, fixed point).

    Parameters
    ----------
    design : Design
    loop_shape : {"file", "auto"}
        QFT: check the design's G and F, or synthesize them (needs a [qft] table).
    plot_dir : path, optional
        QFT: write the Nichols charts, closed-loop checks and time responses (PNG) into this folder.
    """
    from codegen.review import design_report as _design_report

    _design(design)
    problems: list[Problem] = []
    if loop_shape not in ("file", "auto"):
        problems.append(Problem("loop_shape", loop_shape, "'file' or 'auto'", argument=True))
    elif loop_shape == "auto" and design.qft is None:
        problems.append(Problem("loop_shape", "auto", "a design with a [qft] table", argument=True))
    if plot_dir is not None and not isinstance(plot_dir, (str, os.PathLike)):
        problems.append(Problem("plot_dir", plot_dir, "a folder path (str or os.PathLike)", argument=True))
    elif plot_dir is not None:
        if design.qft is None:
            problems.append(Problem("plot_dir", str(plot_dir), "a design with a [qft] table", argument=True))
        elif os.path.exists(plot_dir) and not os.path.isdir(plot_dir):
            problems.append(Problem("plot_dir", str(plot_dir), "a directory (created if missing)", argument=True))
    if problems:
        raise DesignError(problems)
    return _design_report(design, loop_shape=loop_shape, plot_dir=plot_dir)
