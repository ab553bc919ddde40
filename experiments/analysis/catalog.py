"""Names the analyses accept, importable without scipy or python-control.

A config offers them as choices, so they live here, once, for ``testbed run NAME --help`` to
list without loading the analyses (docs/design.md, "Start-up");
:mod:`experiments.analysis.estimators` and :mod:`experiments.analysis.sampled_theory` import
them from here.
"""

from __future__ import annotations

__all__ = ["ESTIMATORS", "COUPLINGS"]

ESTIMATORS = ("ls", "iv", "oe")
"""Names :func:`experiments.analysis.arx.fit_model` (and ``identify(..., estimator=)``) accept."""

COUPLINGS = ("none", "rigid", "pad")
"""How the limb meets the device: no limb, rigidly attached, or through a compliant pad."""
