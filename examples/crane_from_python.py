"""From a notebook: the pendulum crane designed, synthesized, shaped, emitted as C and proved.

Run it as a script (``python examples/crane_from_python.py [OUT]``) or cell by cell in a notebook
(the ``# %%`` markers). Everything goes through ``import codegen``; transfer functions are
python-control objects where a control engineer has them. Writes into OUT (default
``out/crane_from_python``): the generated float32 C and a PNG of the closed-loop runs.
"""

# %% The design: the built-in paper crane, renamed, as a starting point
import sys
from pathlib import Path

import control
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import codegen  # noqa: E402

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/crane_from_python")
paper = codegen.load_design("builtin:pendulum")
print(f"{paper.name}: {paper.description}")

# %% QFT: the tool's own robust controller and prefilter for the uncertain plant
result = codegen.synthesize(paper)
G, F = result.G.to_control(), result.F.to_control()
print("synthesized G(s) =", G)
print(f"high-frequency gain {result.high_frequency_gain_db:.2f} dB; every spec met: {result.check.meets_all}")

# python-control objects go straight back in: checked against the specs, then made the design's
check = codegen.check_qft(paper, G, F)
assert check.meets_all
design = codegen.make_design("crane_qft", base=paper, description="paper crane, QFT-synthesized G and F",
                             controller=G, prefilter=control.ss(F))   # a StateSpace is accepted too

# %% The input shaper on the closed-loop modes of the new loop, and the discretization
shaper = codegen.design_shaper(design)
print(f"shaper: {len(shaper.discrete.taps)} taps over {shaper.discrete.taps[-1].delay_samples} samples")
tables = codegen.discretize(design)
print(f"G(z): {len(tables.controller.sections)} section(s), F(z): {len(tables.prefilter.sections)}")

# %% The C, in memory, then written (atomically, with a manifest)
files = codegen.generate(design, "float32")
codegen.write_files(files, out / design.name / "float32")
print(f"wrote {len(files)} files into {out / design.name / 'float32'}")

# %% The proof: the generated C against the Python reference, bit for bit, in closed loop
verdict = codegen.verify(design, "float32", duration_s=5.0)
print(f"verify: {verdict.steps_compared} steps compared, "
      f"{'identical' if verdict.identical else f'{verdict.mismatches} mismatches'}")
assert verdict.identical

# %% Plot: the generated C driving the nonlinear plant, with and without the shaper
fig, (ax_x, ax_u) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
for shaped in (False, True):
    run = codegen.simulate(design, "step", shaper=shaped, controller="c", target="float32", duration_s=10.0)
    label = f"shaper {'on' if shaped else 'off'}: settling {run.summary()['settling_time_s']} s"
    ax_x.plot(run.t, run.payload_m, label=label)
    ax_u.plot(run.t, run.force_n)
ax_x.set_ylabel("payload (m)")
ax_u.set_ylabel("force (N)")
ax_u.set_xlabel("t (s)")
ax_x.legend()
fig.savefig(out / "crane_qft_step.png", dpi=100)
print(f"plot: {out / 'crane_qft_step.png'}")
