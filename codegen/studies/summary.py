"""Summary statistics of a metric over a study's runs."""

from __future__ import annotations

import numpy as np

__all__ = ["summary_stats"]


def summary_stats(values) -> dict:
    """mean, std, min, 5th/50th/95th percentiles, max of the finite values, and how many were not finite."""
    v = np.asarray(values, dtype=float)
    ok = v[np.isfinite(v)]
    if ok.size == 0:
        return {"count": 0, "not_settled": int(v.size)}
    p5, p50, p95 = np.percentile(ok, [5, 50, 95])
    return {"count": int(ok.size), "not_settled": int(v.size - ok.size), "mean": float(ok.mean()),
            "std": float(ok.std(ddof=1)) if ok.size > 1 else 0.0, "min": float(ok.min()), "p05": float(p5),
            "median": float(p50), "p95": float(p95), "max": float(ok.max())}
