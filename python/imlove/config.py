"""One configuration for all model sizes and loss weights, in five sections: `model` (sizes, inputs,
heads: what the graphs are), `inference` (the selection rules and iterations of imlove.infer and the
Rust CLI), `loss` (weights and training-only rules of imlove.losses), `optim` (optimiser, batches,
seed) and `augment` (training draws and their augmentation).

Every setting has one name, the same in its section and in the flat form `Config.to_dict()` writes
(checkpoints, config.json, metrics.json, the exported manifest.json): `cfg.model.num_points` is
"num_points". `Config.from_dict` reads the flat and the nested form; presets and JSON config files
are written flat (`{"base": "tiny", "point_colors": true}`).

This module holds the base presets (cpu, paper, tiny); each shipped model's recipe is its own
experiments/<model>/config.json, a JSON config whose "base" is a preset or another experiment
(`load_config("imlove-kitchen-i6")`, `python -m imlove.train --config experiments/imlove-kitchen-i6`).
"""
from __future__ import annotations

import copy
import dataclasses
import json
import os
from dataclasses import dataclass, field
from typing import List, Optional


@dataclass
class ModelConfig:
    """What the graphs are: sizes, the point encoder's input, the heads."""
    num_points: int = 1024            # N points per cloud (2048 was ~4x slower per step on 2 cores)
    channels: int = 128               # C feature channels
    image_width: int = 192
    image_height: int = 144
    feature_stride: int = 8           # 2D feature map = image / 8 (24 x 18)
    pyramid_bins: List[int] = field(default_factory=lambda: [1, 2, 3, 6])
    # PointNet++ levels: M_l = ceil(M_{l-1} / ratio_l)  (1024 -> 256 -> 64 -> 16)
    level_ratios: List[int] = field(default_factory=lambda: [4, 4, 4])
    knn: List[int] = field(default_factory=lambda: [32, 16, 16])
    sa_mlps: List[List[int]] = field(default_factory=lambda: [[32, 64], [128, 128], [128, 256]])
    interp_k: int = 3
    # What the PointNet++ groups see of their neighbours: "xyz" (the paper: offsets to the centre)
    # or "ppf" (point-pair features of centre and neighbour: distance and the three angles between
    # the two normals and the offset; invariant to rotation, so the encoder is too).
    point_input: str = "xyz"
    normal_k: int = 0                 # neighbours per normal ("ppf" only; 0 = no normals)
    # Per-point colour as the level-0 features (ours; the paper's input is geometry only): the
    # point encoder takes "colors" [N,4] = (r, g, b) / 255 - 0.5 and a has-colour flag, all zeros
    # for a cloud without colours. Training drops a cloud's colours with aug_color_dropout, so one
    # model serves clouds with and without colour.
    point_colors: bool = False
    attn_heads: int = 4
    freeze_backbone_blocks: int = 5   # stem + first 5 MBConv blocks frozen
    use_image: bool = True
    overlap_evidence: bool = False    # overlap head also sees each point's best descriptor match (ours)
    # A second overlap head for after registration (ours): it also sees each point's distance to
    # the other cloud's nearest point under the pipeline's estimate. Trained in a second stage
    # (train --train-only aligned_overlap; the main loss leaves it alone), see LossConfig.aligned_*.
    aligned_overlap: bool = False

    @property
    def feature_width(self) -> int:
        return self.image_width // self.feature_stride

    @property
    def feature_height(self) -> int:
        return self.image_height // self.feature_stride

    @property
    def head_channels(self) -> int:
        """Channels of the overlap heads' inputs: the cross-fused features and, with
        overlap_evidence, each point's best similarity and soft-max margin."""
        return self.channels + (2 if self.overlap_evidence else 0)

    def level_sizes(self, n: Optional[int] = None) -> List[int]:
        return level_sizes(self.num_points if n is None else n, self.level_ratios)


@dataclass
class InferenceConfig:
    """The rules of imlove.infer.register (and the Rust CLI; listed in manifest.json)."""
    frustum_threshold: float = 0.5    # stage 1 keeps p_frustum > this (at least min_points_frustum)
    overlap_threshold: float = 0.5    # stage 2 keeps p_overlap > this (at least min_points_overlap)
    min_points_frustum: int = 64
    min_points_overlap: int = 32
    temperature: float = 0.07         # of the soft correspondences' softmax (and the overlap evidence's)
    iterations: int = 3


@dataclass
class LossConfig:
    """The weights and training-only rules of imlove.losses."""
    alpha: float = 1.0                # L_C weight
    beta: float = 1.0                 # L_T2 weight
    gamma: float = 1.0                # auxiliary descriptor matching CE (not in the paper)
    corr_radius: float = 0.1          # positive radius for the auxiliary matching loss
    train_iterations: int = 2         # iterations unrolled in training (weights shared)
    detach_pose_weights: bool = False  # L_T2 trains the correspondences, not the overlap scores used as weights
    pose_warmup: float = 0.3          # L_T2 weight is 0 for this fraction of training, then ramps up over 0.1
    train_max_stage1: int = 384       # training only: random subset of the stage-1 sets (compute cap)
    stage2_gt_frustum: float = 0.0    # share of training steps whose stage 2 sees the labelled frustum sets
    # L_A, the after-registration head's loss, sees estimates made by perturbing the ground truth:
    aligned_rot_deg: float = 3.0      # good estimates: rotation angle ~ |N(0, this)| about the overlap centre
    aligned_trans_m: float = 0.05     # ... and translation ~ N(0, this) per axis
    aligned_bad_fraction: float = 0.25  # wrong estimates: angle U(5, 40) deg, translation U(-0.5, 0.5) m


@dataclass
class OptimConfig:
    """The optimiser (AdamW), batches, epochs and the seed of imlove.train."""
    lr: float = 1e-3
    backbone_lr: float = 1e-4
    weight_decay: float = 1e-4
    batch_size: int = 4
    epochs: int = 1000                # upper bound; --minutes usually stops earlier
    seed: int = 0


@dataclass
class AugmentConfig:
    """The training draws of imlove.data and their augmentation."""
    aug_rotation_deg: float = 20.0
    aug_rotation_prob: float = 0.5    # inputs stay in their camera frames otherwise
    aug_jitter_sigma: float = 0.005
    aug_jitter_clip: float = 0.02
    aug_dropout: float = 0.2          # max fraction of points dropped before subsampling
    aug_color: float = 0.2
    aug_color_dropout: float = 0.3    # probability that a training cloud is given as colourless
    train_cached_draws: int = 0       # >0: each triplet's point draws (sampling, indices, normals) are
                                      # computed this many times, then reused at random
    train_sampling: str = "random"    # "random": N random points; "fps": FPS from a random start (as inference)


SECTIONS = {"model": ModelConfig, "inference": InferenceConfig, "loss": LossConfig, "optim": OptimConfig,
            "augment": AugmentConfig}


def _flatten(d: dict) -> dict:
    """A nested (or flat, or mixed) config dict as the flat form."""
    flat = {k: v for k, v in d.items() if not (k in SECTIONS and isinstance(v, dict))}
    for sec in SECTIONS:
        if isinstance(d.get(sec), dict):
            flat.update(d[sec])
    return flat


@dataclass
class Config:
    name: str = "cpu"
    model: ModelConfig = field(default_factory=ModelConfig)
    inference: InferenceConfig = field(default_factory=InferenceConfig)
    loss: LossConfig = field(default_factory=LossConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)
    augment: AugmentConfig = field(default_factory=AugmentConfig)

    def to_dict(self) -> dict:
        """The flat form: {"name": ..., every section's settings by name}."""
        out = {"name": self.name}
        for sec in SECTIONS:
            out.update(dataclasses.asdict(getattr(self, sec)))
        return out

    def to_nested(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "Config":
        """From the flat or the nested form (or a mix); unknown keys are ignored."""
        flat = _flatten(d)
        parts = {sec: kind(**{f.name: copy.deepcopy(flat[f.name]) for f in dataclasses.fields(kind) if f.name in flat})
                 for sec, kind in SECTIONS.items()}
        return cls(name=flat.get("name", cls.name), **parts)

    def replace(self, **flat) -> "Config":
        """A copy with settings changed by their flat names, e.g. cfg.replace(use_image=False)."""
        return Config.from_dict(dict(self.to_dict(), **flat))

    def save(self, path) -> None:
        with open(path, "w") as f:
            json.dump(self.to_dict(), f, indent=2)


def level_sizes(n: int, ratios) -> List[int]:
    sizes = []
    m = n
    for r in ratios:
        m = max(1, -(-m // r))  # ceil
        sizes.append(m)
    return sizes


def _preset(**flat) -> Config:
    return Config.from_dict(flat)


# sized for a 2-core CPU. With the rotation-invariant "ppf" input a rigidly moved source gives
# the same features, so further iterations would repeat the first: one iteration.
# L_T2 is off (beta 0): in a 60-minute run its switching on at 18 minutes was followed by the
# CLI's validation recall falling from 64.7% (15 min) to 47.1% (60 min).
# The recipe of imlove-kitchen, and the base every shipped recipe (experiments/<model>/config.json)
# starts from.
_CPU = dict(point_input="ppf", normal_k=10, iterations=1, train_iterations=1, train_sampling="fps",
            overlap_evidence=True, detach_pose_weights=True, beta=0.0, aligned_overlap=True)

# The base presets. The shipped models' own recipes are experiments/<model>/config.json (see load_config).
PRESETS = {
    "cpu": _preset(**_CPU),
    # sizes of the paper (GPU)
    "paper": _preset(name="paper", num_points=6000, channels=256, image_width=640, image_height=480,
                     sa_mlps=[[64, 128], [128, 256], [256, 512]], attn_heads=8,
                     train_iterations=3, batch_size=8),
    # tiny config for tests
    "tiny": _preset(name="tiny", num_points=256, channels=32, image_width=64, image_height=48,
                    sa_mlps=[[16, 32], [32, 32], [32, 64]], knn=[8, 8, 8], attn_heads=2,
                    min_points_frustum=32, min_points_overlap=16, batch_size=2,
                    point_input="ppf", normal_k=8, overlap_evidence=True, aligned_overlap=True),
}


# experiments/ of the repository: one folder per shipped model's recipe (config.json, train.sh,
# ship.env, results.md, notes.md). IMLOVE_EXPERIMENTS points elsewhere.
EXPERIMENTS = os.environ.get("IMLOVE_EXPERIMENTS") or os.path.normpath(
    os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "experiments"))


def experiments(root: Optional[str] = None) -> List[str]:
    """The names of the experiment folders (those with a config.json), sorted."""
    root = root or EXPERIMENTS
    if not os.path.isdir(root):
        return []
    return sorted(n for n in os.listdir(root) if os.path.isfile(os.path.join(root, n, "config.json")))


def _read_json(path: str) -> dict:
    with open(path) as f:
        return json.load(f)


def experiment_dir(spec: str, root: Optional[str] = None) -> Optional[str]:
    """The experiment folder that `spec` names, or None: a folder with a config.json
    (experiments/imlove-kitchen-i6), an experiment's name (imlove-kitchen-i6), or the "name" its
    config.json sets (cpu-rgb-i6: the name the shipped runs' recorded commands use)."""
    root = root or EXPERIMENTS
    if os.path.isfile(os.path.join(spec, "config.json")):
        return spec
    if os.sep not in spec and "/" not in spec:
        if os.path.isfile(os.path.join(root, spec, "config.json")):
            return os.path.join(root, spec)
        for name in experiments(root):
            if _read_json(os.path.join(root, name, "config.json")).get("name") == spec:
                return os.path.join(root, name)
    return None


def _resolve(spec: str, seen=()) -> dict:
    """The flat settings of a preset, an experiment or a JSON file, with its "base" chain applied."""
    if spec in seen:
        raise ValueError(f"config base loop: {' -> '.join(seen + (spec,))}")
    if spec in PRESETS:
        return PRESETS[spec].to_dict()
    exp = experiment_dir(spec)
    if exp is not None:
        path = os.path.join(exp, "config.json")
    elif os.path.isfile(spec):
        path = spec
    else:
        raise ValueError(f"config {spec!r}: not a preset ({', '.join(PRESETS)}), an experiment "
                         f"({', '.join(experiments()) or 'none in ' + EXPERIMENTS}) or a JSON file")
    flat = _flatten(_read_json(path))
    out = _resolve(flat.pop("base", "cpu"), seen + (spec,))
    out.update(flat)
    return out


def load_config(spec: Optional[str] = None) -> Config:
    """`spec` is a base preset (cpu, paper, tiny), an experiment (its folder, experiments/<model>, or its
    name, e.g. imlove-kitchen-i6, or the name its config sets, e.g. cpu-rgb-i6) or a JSON file (a full
    or partial Config, flat or nested; key "base" names the preset or experiment it starts from,
    default cpu)."""
    return Config.from_dict(_resolve(spec or "cpu"))


def describe_specs() -> str:
    """What --config accepts, for the command lines' help."""
    exps = experiments()
    return (f"a base preset ({', '.join(PRESETS)}), an experiment (experiments/NAME or NAME"
            + (f": {', '.join(exps)}" if exps else "") + "; or the name its config.json sets, e.g. cpu-rgb-i6) "
            "or a JSON config file (\"base\" names the preset or experiment it starts from)")
