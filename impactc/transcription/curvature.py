"""Products of a Hessian with the Jacobians that carry it to other variables: J' H J, the
Gauss-Newton Hessian's (stage_classes) and a composed exact Hessian's
(export/backends/step_hessian)."""

from __future__ import annotations

from typing import Any

import casadi as ca


def symmetric_product(J: Any, HJ: Any) -> Any:
    """J' (H J) for a symmetric H, each entry of the lower triangle one dot product, mirrored
    (half the multiplications of the full product)."""
    n = J.shape[1]
    out = ca.SX.zeros(n, n)
    for b in range(n):
        for a in range(b, n):
            entry = ca.dot(J[:, a], HJ[:, b])
            if entry.is_zero():
                continue
            out[a, b] = entry
            out[b, a] = entry
    return out
