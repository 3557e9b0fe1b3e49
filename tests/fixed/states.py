"""The whole state of a fixed-point block, from the C struct and from the Python reference, comparable."""

from __future__ import annotations

__all__ = ["c_state", "ref_state", "compact_shaper_buf", "mirror_halves"]


def mirror_halves(buf, shaper) -> list[tuple[list, list]]:
    """Per stage, the two halves of a mirrored delay line as the C holds it (``shaper.layout ==
    "mirrored"``: ``2 * length`` samples per stage, both halves equal after every write)."""
    out, at = [], 0
    for st in shaper.stages:
        out.append((list(buf[at:at + st.length]), list(buf[at + st.length:at + 2 * st.length])))
        at += 2 * st.length
    return out


def compact_shaper_buf(buf, shaper) -> list:
    """The C's delay lines in the compact layout (the Python reference's): a mirrored stage's
    first half is its compact line (the sample at ``head`` is written to both halves)."""
    if shaper.layout != "mirrored":
        return list(buf[0:shaper.buffer_samples])
    return [v for first, _ in mirror_halves(buf, shaper) for v in first]


def c_state(c) -> dict:
    """The C state (FixedCController) as plain lists and ints."""
    s = c.s
    ft = c.tables
    out = {
        "pre_z": list(s.pre_z[0:5 * len(ft.prefilter)]),
        "ctl_z": list(s.ctl_z[0:5 * len(ft.controller)]),
        "position_counts": int(s.position_counts), "last_count": int(s.last_count),
        "tick": int(s.shaper_tick), "x0": int(s.x0), "last_reference": int(s.last_reference),
        "shaped": int(s.shaped), "force": int(s.force), "status": int(s.status),
        "shaper_enabled": bool(s.shaper_enabled),
    }
    if ft.shaper is not None:
        out["shaper_buf"] = compact_shaper_buf(s.shaper_buf, ft.shaper)
        out["shaper_head"] = list(s.shaper_head[0:len(ft.shaper.stages)])
    if ft.integrator is not None:
        out["ctl_w"] = int(s.ctl_w)
    return out


def ref_state(r) -> dict:
    """The Python reference's state in the layout of :func:`c_state`."""
    out = {
        "pre_z": [v for z in r.prefilter.z for v in z],
        "ctl_z": [v for z in r.controller.z for v in z],
        "position_counts": r.position_counts, "last_count": r.last_count, "tick": r.tick, "x0": r.x0,
        "last_reference": r.last_reference, "shaped": r.shaped, "force": r.force, "status": r.status,
        "shaper_enabled": r.shaper_enabled,
    }
    if r.tables.shaper is not None:
        out["shaper_buf"] = [v for st in r.stages for v in st.buf]
        out["shaper_head"] = [st.head for st in r.stages]
    if r.integrator is not None:
        out["ctl_w"] = r.integrator.w
    return out
