"""Parameters of the seed's elbow experiment (:mod:`experiments.elbow_cocontraction.run`): the
elbow protocol's (:class:`experiments.scenes.elbow_protocol_config.ElbowProtocolConfig`)."""

from __future__ import annotations

from dataclasses import dataclass

from experiments.scenes.elbow_protocol_config import ElbowProtocolConfig

__all__ = ["ElbowCocontractionConfig"]


@dataclass(frozen=True)
class ElbowCocontractionConfig(ElbowProtocolConfig):
    """Every parameter of the elbow experiment (SI units)."""
