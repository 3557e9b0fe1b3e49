"""Fixed-point arithmetic engine (q31, q15): realization, range analysis, formats, quantization.

This package knows numbers, not design files. One module per step:

* :mod:`~codegen.fixed.realize`: the fixed-point cascade (real pole pairs split into first-order
  DF1 sections) and its sensitivity against tf2sos's biquads;
* :mod:`~codegen.fixed.ranges`: guaranteed node bounds from l1 norms, with rounding;
* :mod:`~codegen.fixed.formats`: Q formats and :func:`to_fixed`, the one rounding rule;
* :mod:`~codegen.fixed.quantize`: sections with per-section post-shift, constant multipliers,
  shaper taps summing to one, each with its no-overflow proof;
* :mod:`~codegen.fixed.interface`: the reference input and force output in SI units;
* :mod:`~codegen.fixed.stability`: section poles and the sampled loop on the plant family.

What uses it, one layer up each:

* :mod:`codegen.design.fixed_section`: the ``[fixed_point]`` design-file section (headroom,
  resolutions, post-shift limit, error feedback);
* :mod:`codegen.tables.fixed`: :func:`~codegen.tables.fixed.fixed_tables`, every integer of a target;
* :mod:`codegen.emit.fixed_context`: the render context (and the stability re-check at build time);
* :mod:`codegen.proof.accuracy`: closed-loop cost against float64, measured node peaks;
* :mod:`codegen.proof.fixed_cmodule`: the compiled block as a simulator ``Controller``;
* :mod:`codegen.review.fixed_point`: the ``fixed_point`` key of ``codegen design --json``.

The Python reference is :class:`codegen.reference.fixed_ref.FixedReference`; the C runtime is
``templates/runtime/cg_q31.c``, ``cg_q15.c`` and the fixed-point section of ``cg_runtime.h``.
"""

from codegen.fixed.formats import QFormat, to_fixed
__all__ = ["QFormat", "to_fixed"]
