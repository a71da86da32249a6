"""`Result`: one registered pair, as `imlove register --json` reports it, with numpy arrays."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, Dict, Tuple

import numpy as np


@dataclass(frozen=True, eq=False)
class Masks:
    """One cloud's network points (the model's N, in the clouds' unit) with their probabilities of
    lying in the image's frustum and in the overlap, as `register --masks` writes them."""

    points: np.ndarray
    """(N, 3) float32."""
    frustum: np.ndarray
    """(N,) float64."""
    overlap: np.ndarray
    """(N,) float64: the after-registration head's where the model has it, else stage 2's."""


@dataclass(frozen=True, eq=False)
class Result:
    """A registered pair: T (4x4, T·P ≈ Q, in the clouds' unit), its rotation R and translation t,
    the confidence, the estimated overlap, each cloud's masks, the timings, and the whole report
    that `imlove register --json` prints (`report`)."""

    T: np.ndarray
    R: np.ndarray
    t: np.ndarray
    confidence: float
    """With the verified selection (the default), the probability that T is right (below 0.5,
    `report["likely_wrong"]`); with the other rules, the kept candidate's score under the rule."""
    estimated_overlap: Tuple[float, float]
    """The fractions of P's and of Q's network points predicted in the overlap."""
    units: str
    """The clouds' unit: `m`, `cm` or `mm` (detected unless given with `units=`)."""
    p_masks: Masks
    q_masks: Masks
    timings: Dict[str, Any]
    """Seconds by stage (`register --json`'s `timings_s`)."""
    seconds: float
    """This call's time: reading the inputs and registering them."""
    dropped: Tuple[int, int] = (0, 0)
    """Points of P and Q dropped for NaN or infinite coordinates."""
    report: Dict[str, Any] = field(default_factory=dict)
    """`imlove register --json`'s report, field for field."""

    @classmethod
    def from_core(cls, raw: Dict[str, Any]) -> "Result":
        report = json.loads(raw["report"])
        T = raw["T"]
        return cls(
            T=T,
            R=T[:3, :3].copy(),
            t=T[:3, 3].copy(),
            confidence=float(report["confidence"]),
            estimated_overlap=(float(report["estimated_overlap"]["p"]), float(report["estimated_overlap"]["q"])),
            units=str(report["units"]["unit"]),
            p_masks=Masks(raw["p_points"], raw["p_frustum"], raw["p_overlap"]),
            q_masks=Masks(raw["q_points"], raw["q_frustum"], raw["q_overlap"]),
            timings=report["timings_s"],
            seconds=float(raw["seconds"]),
            dropped=tuple(raw["dropped"]),
            report=report,
        )

    def to_json(self, indent: int = 2) -> str:
        """The report as `imlove register --json` prints it."""
        return json.dumps(self.report, indent=indent)

    def __repr__(self) -> str:
        o = self.estimated_overlap
        return (f"Result(confidence={self.confidence:.3f}, estimated_overlap=({o[0]:.2f}, {o[1]:.2f}), "
                f"units={self.units!r}, seconds={self.seconds:.3f}, T=\n{np.array2string(self.T, precision=6)})")
