"""The outputs of ImLoveNet's stages, one dataclass per concept of the paper.

One direction src -> tgt of one iteration goes through:
  encoding + fusion  -> `CloudFeatures` per cloud (fused per-point features, frustum logits)
  stage 1            -> `FrustumSelection`: the points of each cloud kept as inside the image's frustum
  stage 2            -> `OverlapStage`: overlap logits and descriptors of the stage-1 points, and the
                        points kept as overlapping
  soft matching      -> `SoftCorrespondences`: each kept source point and its softly matched target
                        position (the descriptor-similarity-weighted mean of the kept target points)
  weighted Kabsch    -> `KabschStep`: the rigid step that best moves the sources onto their targets
`DirectionStep` bundles the last four. Training (imlove.losses, torch tensors with gradients) and
inference (imlove.infer, numpy float64 like the Rust CLI) fill the same dataclasses.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, List, Optional

import numpy as np

Array = Any  # torch.Tensor (training) or np.ndarray (inference)


@dataclass
class CloudFeatures:
    """Encoding and fusion of one cloud: fused point features and frustum logits [N,2]. `fused` is
    [N,C] in training and [1,N,C] in inference (as the fusion graph returns it, the overlap graphs'
    input)."""
    fused: Array
    frustum_logits: Array


@dataclass
class FrustumSelection:
    """Stage 1: indices (int64, ascending) of the source's and the target's points kept as in the frustum."""
    src: np.ndarray
    tgt: np.ndarray


@dataclass
class OverlapStage:
    """Stage 2 on the stage-1 points: overlap logits [Ns,2] / [Nt,2], unit descriptors [Ns,C] / [Nt,C],
    positive-class probabilities, and `keep_*`, the positions within the stage-1 sets of the points
    kept as overlapping (imlove.geometry.select)."""
    logits_src: Array
    logits_tgt: Array
    desc_src: Array
    desc_tgt: Array
    prob_src: Array
    prob_tgt: Array
    keep_src: np.ndarray
    keep_tgt: np.ndarray


@dataclass
class SoftCorrespondences:
    """Kept source points [K,3] (in the current frame), their soft targets [K,3] (target frame):
    target_i = sum_j softmax_j(desc_src_i . desc_tgt_j / temperature) tgt_j, and weights [K]
    (the sources' overlap probabilities)."""
    src: Array
    target: Array
    weight: Array


@dataclass
class KabschStep:
    """The weighted Kabsch step R [3,3], t [3] (float64): argmin sum_i w_i |R src_i + t - target_i|^2."""
    R: Array
    t: Array


@dataclass
class DirectionStep:
    """One iteration of one direction: stage 1, stage 2, the soft correspondences and the step."""
    stage1: FrustumSelection
    overlap: OverlapStage
    correspondences: SoftCorrespondences
    step: KabschStep


@dataclass
class IterationResult:
    """One inference iteration: the stages, the step and the accumulated transform as 4x4 (float64),
    the weighted residual sum_i w_i |R s_i + t - target_i| / sum_i w_i, and the frustum probabilities."""
    stages: DirectionStep
    T_step: np.ndarray
    T: np.ndarray
    residual: float
    frustum_prob_src: np.ndarray
    frustum_prob_tgt: np.ndarray

    def as_dict(self) -> Dict[str, Any]:
        """A flat view under the names of the parity fixture's `infer.<direction>.it<k>.*` arrays."""
        s = self.stages
        return {"T_step": self.T_step, "T": self.T, "residual": self.residual,
                "frustum_prob_src": self.frustum_prob_src, "frustum_prob_tgt": self.frustum_prob_tgt,
                "stage1_src": s.stage1.src, "stage1_tgt": s.stage1.tgt,
                "overlap_prob_src": s.overlap.prob_src, "overlap_prob_tgt": s.overlap.prob_tgt,
                "stage2_src": s.stage1.src[s.overlap.keep_src], "stage2_tgt": s.stage1.tgt[s.overlap.keep_tgt],
                "weights": s.correspondences.weight, "targets": s.correspondences.target}


@dataclass
class DirectionResult:
    """All iterations of one direction; T (4x4, src -> tgt) and residual are the last iteration's."""
    iterations: List[IterationResult]

    @property
    def T(self) -> np.ndarray:
        return self.iterations[-1].T

    @property
    def residual(self) -> float:
        return self.iterations[-1].residual


@dataclass
class Registration:
    """The result of imlove.infer.register: T (4x4 float64, T.P ~ Q) from the chosen direction
    ("p_to_q" or "q_to_p", the lower last residual), both directions, the frustum probabilities of
    all points of P and Q, and (with details) their fused features [1,N,C]."""
    T: np.ndarray
    direction: str
    directions: Dict[str, DirectionResult]
    frustum_prob_p: np.ndarray
    frustum_prob_q: np.ndarray
    fused_p: Optional[np.ndarray] = None
    fused_q: Optional[np.ndarray] = None
