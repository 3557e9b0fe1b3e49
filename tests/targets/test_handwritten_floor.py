"""The hand-written floors of the benchmark (``benchmarks/handwritten/``), issue 14 item 1.

Each is what a careful engineer writes by hand for the built-in pendulum design on one target,
with the generated step's arithmetic; the benchmark's ratio generated / hand-written is only a
cost comparison if both produce the same outputs, so ``measure_figures`` replays the trace on the
part and refuses a hand-written step that differs from the Python reference in any record. Here:
every floor passes that check on every part of its target, and a floor with one amplitude read
from the wrong index is refused.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from codegen.numeric import numeric_target
from codegen.proof.cortex_m import measure_figures, measurement_trace, record_trace

pytestmark = pytest.mark.qemu

HAND = Path(__file__).resolve().parents[2] / "benchmarks" / "handwritten"


def _source(target: str) -> str:
    return (HAND / f"pendulum_{numeric_target(target).suffix}.c").read_text()


@pytest.fixture(scope="module")
def short_traces(design):
    out = {}

    def get(target):
        if target not in out:
            out[target] = measurement_trace(record_trace(design, target, 4.0, only=("square shaped",)), steps=1500)
        return out[target]
    return get


@pytest.mark.parametrize("target", ["float32", "q31", pytest.param("float64", marks=pytest.mark.slow),
                                    pytest.param("q15", marks=pytest.mark.slow)])
def test_hand_written_floor_is_bit_identical_on_its_parts(design, short_traces, tmp_path, target):
    trace = short_traces(target)
    for machine in numeric_target(target).parts:
        hand = measure_figures(design, target, machine, "-O2", trace, tmp_path / machine, variant="hand",
                               hand_source=_source(target))
        assert hand.instructions_per_step > 0 and hand.fused_multiply_adds == 0


def test_a_hand_written_floor_with_one_wrong_amplitude_is_refused(design, short_traces, tmp_path):
    text = _source("float32")
    old = "        acc = acc + TAP(D4, shaper_amps[K + 4]);"
    assert old in text
    with pytest.raises(ValueError, match=r"hand_source: the hand-written step differs from the Python reference"):
        measure_figures(design, "float32", "m4f", "-O2", short_traces("float32"), tmp_path, variant="hand",
                        hand_source=text.replace(old, "        acc = acc + TAP(D4, shaper_amps[K + 3]);"))


@pytest.mark.parametrize("target", ["float32", pytest.param("float64", marks=pytest.mark.slow)])
def test_mirrored_floor_is_bit_identical_on_its_part(design, tmp_path, target):
    """The floors of the mirrored layout (``PENDULUM_HAND_MIRRORED`` in ``pendulum_<sfx>.c``) on the mirrored
    design."""
    from dataclasses import replace

    mirrored = replace(design, shaper=replace(design.shaper, layout="mirrored", max_buffer_samples=1 << 16))
    trace = measurement_trace(record_trace(mirrored, target, 4.0, only=("square shaped",)), steps=1500)
    text = "#define PENDULUM_HAND_MIRRORED 1\n" + _source(target)   # as benchmarks/bench_targets.py selects it
    for machine in numeric_target(target).parts:
        hand = measure_figures(mirrored, target, machine, "-O2", trace, tmp_path / machine, variant="hand",
                               hand_source=text)
        assert hand.instructions_per_step > 0 and hand.fused_multiply_adds == 0
