"""Sub-claims that several lessons' checks make alike (tutorial IV-A, III)."""

from __future__ import annotations

import numpy as np

from app.course.lesson import Claim

__all__ = ["eol_grows_ecl_zero"]


def eol_grows_ecl_zero(
    converged: bool, eol_mm, predicted_mm, residual_mm, ecl_mm, tolerance_mm: float
) -> tuple[Claim, ...]:
    """EOL ends off the goal by what the calibration error predicts, growing with it; ECL ends
    on it (tutorial IV-A: "ECL ... is insensitive to calibration errors").

    ``eol_mm``, ``predicted_mm``, ``residual_mm``: per error size, where the EOL run ended
    [mm] from the goal, where it must end, and its own residual error (the tolerance it
    stopped at); ``ecl_mm``: where the ECL runs ended [mm].
    """
    eol, predicted, residual = (np.asarray(a, dtype=float) for a in (eol_mm, predicted_mm,
                                                                     residual_mm))  # fmt: skip
    miss = np.abs(eol - predicted)  # [mm] how far EOL ends from where it must
    return (
        Claim.holds("all-converge", converged),
        Claim.above("eol-growth-mm", float(np.min(np.diff(eol))), 0.0),
        Claim.holds(
            "eol-ends-as-predicted", np.all(miss <= residual + 1e-9), float(np.max(miss - residual))
        ),
        Claim.below("ecl-end-mm", float(np.max(ecl_mm)), tolerance_mm),
    )
