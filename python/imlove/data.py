"""Triplet dataset (format written by `imlove make-triplets`), augmentation, sampling."""
from __future__ import annotations

import concurrent.futures
import json
import multiprocessing
import os
from typing import Dict, List, Optional

import numpy as np
from PIL import Image

from .config import Config
from .geometry import inv_T, random_rotation, transform_np
from .indices import cloud_inputs, color_features, fps, moved_inputs, sample_input
from .model import IMAGENET_MEAN, IMAGENET_STD
from .packed import SUFFIX as PACK_SUFFIX
from .packed import read_pack
from .ply import read_ply


def load_image(path, width, height):
    """RGB uint8 [height,width,3] of an image file (a path or a file object) and its own (width, height):
    PIL bilinear (triangle filter) resize to exactly width x height."""
    im = Image.open(path).convert("RGB")
    full = im.size
    if im.size != (width, height):
        im = im.resize((width, height), Image.BILINEAR)
    return np.asarray(im, np.uint8), full


def normalise_image(rgb_u8):
    """uint8 HWC RGB -> float32 [1,3,H,W]: (x/255 - mean) / std."""
    x = rgb_u8.astype(np.float32) / 255.0
    x = (x - np.array(IMAGENET_MEAN, np.float32)) / np.array(IMAGENET_STD, np.float32)
    return np.ascontiguousarray(x.transpose(2, 0, 1)[None])


def read_T(path):
    return np.loadtxt(path, dtype=np.float64).reshape(4, 4)


class Triplet:
    """Raw arrays of one triplet: a folder of `imlove make-triplets`, or a packed `.npz`
    (imlove.pack, read into the same arrays)."""

    def __init__(self, folder: str, cfg: Config):
        self.folder = folder
        self.draws: List[Dict] = []   # training draws reused by _cached_draw
        if folder.endswith(PACK_SUFFIX):
            self.name = os.path.basename(folder)[:-len(PACK_SUFFIX)]
            self._read_pack(folder, cfg)
            return
        self.name = os.path.basename(folder.rstrip("/"))
        self.P, self.P_rgb = read_ply(os.path.join(folder, "P.ply"))
        self.Q, self.Q_rgb = read_ply(os.path.join(folder, "Q.ply"))
        self.T = read_T(os.path.join(folder, "gt.txt"))
        self.P_frustum = np.load(os.path.join(folder, "P_frustum.npy")).astype(np.int64)
        self.P_overlap = np.load(os.path.join(folder, "P_overlap.npy")).astype(np.int64)
        self.Q_frustum = np.load(os.path.join(folder, "Q_frustum.npy")).astype(np.int64)
        self.Q_overlap = np.load(os.path.join(folder, "Q_overlap.npy")).astype(np.int64)
        self.image, full = load_image(os.path.join(folder, "I.png"), cfg.model.image_width, cfg.model.image_height)
        self.full_size = full
        pi_path = os.path.join(folder, "PI.npy")
        self.PI = np.load(pi_path).astype(np.float32) if os.path.exists(pi_path) else np.zeros((0, 3), np.float32)
        pix_path = os.path.join(folder, "PI_pixels.npy")
        self.PI_pixels = (np.load(pix_path).astype(np.float32) if os.path.exists(pix_path)
                          else np.zeros((0, 2), np.float32))
        # P_I's colours: I's pixels under its points (P_I is I's own depth cloud).
        self.PI_rgb = None
        if cfg.model.point_colors and len(self.PI) > 0:
            full_rgb = np.asarray(Image.open(os.path.join(folder, "I.png")).convert("RGB"), np.uint8)
            col = np.clip(self.PI_pixels[:, 0].astype(np.int64), 0, full_rgb.shape[1] - 1)
            row = np.clip(self.PI_pixels[:, 1].astype(np.int64), 0, full_rgb.shape[0] - 1)
            self.PI_rgb = full_rgb[row, col]
        meta_path = os.path.join(folder, "meta.json")
        self.meta = json.load(open(meta_path)) if os.path.exists(meta_path) else {}

    def _read_pack(self, path: str, cfg: Config):
        d = read_pack(path)
        for k in ("P", "Q", "P_rgb", "Q_rgb", "P_frustum", "P_overlap", "Q_frustum", "Q_overlap", "T", "PI",
                  "PI_pixels", "full_size", "meta"):
            setattr(self, k, d[k])
        self.PI_rgb = d["PI_rgb"] if cfg.model.point_colors else None
        self.image, _ = load_image(d["image_file"], cfg.model.image_width, cfg.model.image_height)


def list_triplets(root: str) -> List[str]:
    man = json.load(open(os.path.join(root, "manifest.json")))
    return [os.path.join(root, n) for n in man["triplets"]]


def pi_cells(pixels, full_size, cfg: Config):
    """Flat index (row * w + col) of each P_I pixel on the 1/8 feature map (nearest cell)."""
    W0, H0 = full_size
    w, h = cfg.model.feature_width, cfg.model.feature_height
    col = np.clip(np.floor(pixels[:, 0] * (w / W0)), 0, w - 1).astype(np.int64)
    row = np.clip(np.floor(pixels[:, 1] * (h / H0)), 0, h - 1).astype(np.int64)
    return row * w + col


def _subsample(rng, points, n, dropout, how="random"):
    """Indices of n training points: a random dropout, then n random points ("random") or FPS from a
    random start ("fps", the inference rule's spacing). Fewer than n points are repeated at random."""
    n_have = len(points)
    keep = np.arange(n_have)
    if dropout > 0 and n_have > 0:
        frac = rng.uniform(0, dropout)
        keep = keep[rng.random(n_have) >= frac]
        if len(keep) == 0:
            keep = np.arange(n_have)
    if how == "fps" and len(keep) > n:
        keep = rng.permutation(keep)
        return keep[fps(points[keep], n)]
    return rng.choice(keep, n, replace=len(keep) < n)


def color_jitter(rng, img_u8, a):
    x = img_u8.astype(np.float32) / 255.0
    x = x * rng.uniform(1 - a, 1 + a)                                  # brightness
    m = x.mean()
    x = (x - m) * rng.uniform(1 - a, 1 + a) + m                        # contrast
    g = x.mean(axis=2, keepdims=True)
    x = (x - g) * rng.uniform(1 - a, 1 + a) + g                        # saturation
    return (np.clip(x, 0, 1) * 255.0 + 0.5).astype(np.uint8)


def point_color_jitter(rng, rgb_u8, a):
    """The same brightness / contrast / saturation jitter as `color_jitter`, on per-point colours."""
    return color_jitter(rng, rgb_u8[None], a)[0]


def _cloud_colors(rng, rgb, idx, cfg: Config, train: bool):
    """The colours of the sampled points (uint8 [n,3]) or None: none stored, or dropped in training."""
    if rgb is None:
        return None
    if train and rng.random() < cfg.augment.aug_color_dropout:
        return None
    c = rgb[idx]
    return point_color_jitter(rng, c, cfg.augment.aug_color) if train and cfg.augment.aug_color > 0 else c


def _draw(t: Triplet, cfg: Config, rng: Optional[np.random.Generator], train: bool) -> Dict:
    """Which points of P, Q (and P_I in training) a sample takes, and their encoder inputs (indices,
    normals) on the unaugmented points: the costly part of a sample."""
    N = cfg.model.num_points
    if train:
        ip = _subsample(rng, t.P, N, cfg.augment.aug_dropout, cfg.augment.train_sampling)
        iq = _subsample(rng, t.Q, N, cfg.augment.aug_dropout, cfg.augment.train_sampling)
    else:
        ip = sample_input(t.P, N)
        iq = sample_input(t.Q, N)
    d = {"ip": ip, "iq": iq, "idx_P": cloud_inputs(t.P[ip], cfg), "idx_Q": cloud_inputs(t.Q[iq], cfg)}
    if train and cfg.model.use_image and len(t.PI) > 0:
        r = rng if rng is not None else np.random.default_rng(0)
        ii = _subsample(r, t.PI, N, 0.0, cfg.augment.train_sampling)
        d["ii"] = ii
        d["idx_PI"] = cloud_inputs(t.PI[ii], cfg)
    return d


def _cached_draw(t: Triplet, cfg: Config, rng: np.random.Generator) -> Dict:
    """A training draw: a new one while the triplet has fewer than cfg.augment.train_cached_draws, else one
    of those at random (sampling, kNN and normals are most of a step's data time; the rotation,
    jitter and colour augmentations stay fresh in every sample)."""
    if cfg.augment.train_cached_draws <= 0:
        return _draw(t, cfg, rng, True)
    cache = t.draws
    if len(cache) < cfg.augment.train_cached_draws:
        cache.append(_draw(t, cfg, rng, True))
        return cache[-1]
    return cache[rng.integers(len(cache))]


def _draws_of(job):
    """A worker's part of `prefill_draws`: the draws of one triplet from its own seeded generator."""
    t, cfg, seed = job
    rng = np.random.default_rng(seed)
    return [_draw(t, cfg, rng, True) for _ in range(cfg.augment.train_cached_draws)]


def prefill_draws(triplets: List[Triplet], cfg: Config, workers: int, seed: int) -> None:
    """Fills every triplet's draw cache (cfg.augment.train_cached_draws draws) up front in `workers`
    processes, so that training starts with its data preparation done (on a GPU machine the first
    epochs would otherwise wait for it). Triplet i draws from the generator seeded (seed, i)."""
    k = cfg.augment.train_cached_draws
    todo = [i for i, t in enumerate(triplets) if len(t.draws) < k]
    if k <= 0 or not todo:
        return
    with concurrent.futures.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork")) as ex:
        jobs = [(triplets[i], cfg, (seed, i)) for i in todo]
        for i, draws in zip(todo, ex.map(_draws_of, jobs, chunksize=8)):
            triplets[i].draws = draws


def make_sample(t: Triplet, cfg: Config, rng: Optional[np.random.Generator], train: bool) -> Dict:
    """One training / validation sample: P, Q, P_I sampled to N with all encoder inputs; in
    training augmented by a rotation of P or Q (normals rotated with it), jitter, colour jitter
    and colour dropout."""
    d = _cached_draw(t, cfg, rng) if train else _draw(t, cfg, rng, False)
    ip, iq = d["ip"], d["iq"]
    idx_P, idx_Q = dict(d["idx_P"]), dict(d["idx_Q"])
    P = t.P[ip].astype(np.float64)
    Q = t.Q[iq].astype(np.float64)
    T = t.T.copy()
    img = t.image
    if train:
        Ra = random_rotation(rng, cfg.augment.aug_rotation_deg if rng.random() < cfg.augment.aug_rotation_prob else 0.0)
        A = np.eye(4)
        A[:3, :3] = Ra
        if rng.random() < 0.5:   # rotate P: P' = A P, T' = T A^-1
            P = transform_np(A, P)
            T = T @ inv_T(A)
            idx_P = moved_inputs(idx_P, Ra)
        else:                    # rotate Q: Q' = A Q, T' = A T
            Q = transform_np(A, Q)
            T = A @ T
            idx_Q = moved_inputs(idx_Q, Ra)
        for X in (P, Q):
            clip = cfg.augment.aug_jitter_clip
            X += np.clip(rng.normal(scale=cfg.augment.aug_jitter_sigma, size=X.shape), -clip, clip)
        if cfg.augment.aug_color > 0:
            img = color_jitter(rng, img, cfg.augment.aug_color)
    if cfg.model.point_colors:
        idx_P["colors"] = color_features(_cloud_colors(rng, t.P_rgb, ip, cfg, train), len(ip))
        idx_Q["colors"] = color_features(_cloud_colors(rng, t.Q_rgb, iq, cfg, train), len(iq))
    s = {
        "name": t.name, "P": P.astype(np.float32), "Q": Q.astype(np.float32), "T": T,
        "P_frustum": t.P_frustum[ip], "P_overlap": t.P_overlap[ip],
        "Q_frustum": t.Q_frustum[iq], "Q_overlap": t.Q_overlap[iq],
        "image": normalise_image(img)[0],
        "idx_P": idx_P,
        "idx_Q": idx_Q,
    }
    if "ii" in d:
        ii = d["ii"]
        s["PI"] = t.PI[ii]
        s["PI_cells"] = pi_cells(t.PI_pixels[ii], t.full_size, cfg)
        s["idx_PI"] = dict(d["idx_PI"])
        if cfg.model.point_colors:
            s["idx_PI"]["colors"] = color_features(_cloud_colors(rng, t.PI_rgb, ii, cfg, train), len(ii))
    return s
