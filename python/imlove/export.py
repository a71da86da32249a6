"""ONNX export, manifest and parity fixtures.

  python -m imlove.export --checkpoint RUN/best.pt --out models/imlove-kitchen [--metrics RUN/metrics.json]
  python -m imlove.export --checkpoint RUN/best.pt --parity-fixture TRIPLET_DIR --fixture-out OUT_DIR
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import warnings
from datetime import datetime, timezone

import numpy as np
import torch
import torch.nn as nn

from .config import Config
from .data import load_image, normalise_image
from .geometry import nearest_distances
from .indices import cloud_inputs, sample_input
from .infer import register
from .model import IMAGENET_MEAN, IMAGENET_STD, ImLoveNet
from .ply import read_ply

OPSET = 17
MANIFEST_VERSION = 2  # 2: the overlap graph gives its heads' inputs to the after-registration head; descriptors graph


class _Image(nn.Module):
    def __init__(self, net):
        super().__init__()
        self.m = net.image_encoder

    def forward(self, image):
        return self.m(image)


class _Points(nn.Module):
    def __init__(self, net):
        super().__init__()
        self.m = net.point_encoder

    def forward(self, points, *idx):
        return self.m(points, *idx)


class _Fusion(nn.Module):
    def __init__(self, net):
        super().__init__()
        self.m = net.fusion

    def forward(self, point_features, f2d=None, f3d_mimic=None):
        return self.m(point_features, f2d, f3d_mimic)


class _Overlap(nn.Module):
    """Stage 2: logits, descriptors and the heads' inputs (which the after-registration head reuses)."""

    def __init__(self, net):
        super().__init__()
        self.m = net.overlap

    def forward(self, fused_p, fused_q):
        p2, q2, dp, dq = self.m.descriptors(fused_p, fused_q)
        sims = self.m.similarities(dp, dq)
        hp, hq = self.m.heads_from(p2, q2, sims)
        nearest = self.m.nearest(sims)
        return (self.m.overlap(hp), self.m.overlap(hq), dp, dq, hp, hq) + nearest


class _Descriptors(nn.Module):
    """The overlap graph's descriptors and nearest descriptors alone (for matching further samples:
    no heads, no evidence)."""

    def __init__(self, net):
        super().__init__()
        self.m = net.overlap

    def forward(self, fused_p, fused_q):
        dp, dq = self.m.descriptors(fused_p, fused_q)[2:]
        return (dp, dq) + self.m.nearest(self.m.similarities(dp, dq))


class _AlignedOverlap(nn.Module):
    def __init__(self, net):
        super().__init__()
        self.m = net.overlap

    def forward(self, head_p, head_q, near_p, near_q):
        return self.m.aligned_from_heads(head_p, head_q, near_p, near_q)


def graph_specs(cfg: Config):
    """name -> (file, inputs [(name, dtype, shape)], outputs [(name, dtype, shape)])."""
    C, H, W = cfg.model.channels, cfg.model.image_height, cfg.model.image_width
    h, w = cfg.model.feature_height, cfg.model.feature_width
    L = len(cfg.model.level_ratios)
    pts_in = [("points", "float32", [1, "N", 3])]
    if cfg.model.normal_k > 0:
        pts_in.append(("normals", "float32", [1, "N", 3]))
    if cfg.model.point_colors:
        pts_in.append(("colors", "float32", [1, "N", 4]))
    for l in range(1, L + 1):
        pts_in += [(f"fps{l}", "int64", [1, f"M{l}"]), (f"group{l}", "int64", [1, f"M{l}", f"K{l}"])]
    for l in range(1, L + 1):
        pts_in.append((f"interp{l}", "int64", [1, "N" if l == 1 else f"M{l - 1}", cfg.model.interp_k]))
    specs = {}
    if cfg.model.use_image:
        specs["image_encoder"] = ("image_encoder.onnx", [("image", "float32", [1, 3, H, W])],
                                  [("f2d", "float32", [1, C, h, w]), ("f3d_mimic", "float32", [1, C, h, w])])
    specs["point_encoder"] = ("point_encoder.onnx", pts_in, [("features", "float32", [1, "N", C])])
    fin = [("point_features", "float32", [1, "N", C])]
    if cfg.model.use_image:
        fin += [("f2d", "float32", [1, C, h, w]), ("f3d_mimic", "float32", [1, C, h, w])]
    specs["fusion"] = ("fusion.onnx", fin, [("fused", "float32", [1, "N", C]),
                                             ("frustum_logits", "float32", [1, "N", 2])])
    ch = cfg.model.head_channels
    pair_in = [("fused_p", "float32", [1, "Np", C]), ("fused_q", "float32", [1, "Nq", C])]
    desc_out = [("desc_p", "float32", [1, "Np", C]), ("desc_q", "float32", [1, "Nq", C])]
    nearest_out = [("nearest_p", "int64", [1, "Np"]), ("nearest_q", "int64", [1, "Nq"])]
    specs["overlap"] = ("overlap.onnx", pair_in,
                        [("overlap_logits_p", "float32", [1, "Np", 2]), ("overlap_logits_q", "float32", [1, "Nq", 2])]
                        + desc_out + [("head_p", "float32", [1, "Np", ch]), ("head_q", "float32", [1, "Nq", ch])]
                        + nearest_out)
    specs["descriptors"] = ("descriptors.onnx", pair_in, desc_out + nearest_out)
    if cfg.model.aligned_overlap:
        specs["aligned_overlap"] = ("aligned_overlap.onnx",
                                    [("head_p", "float32", [1, "Np", ch]), ("head_q", "float32", [1, "Nq", ch]),
                                     ("near_p", "float32", [1, "Np", 1]), ("near_q", "float32", [1, "Nq", 1])],
                                    [("aligned_logits_p", "float32", [1, "Np", 2]),
                                     ("aligned_logits_q", "float32", [1, "Nq", 2])])
    return specs


def example_inputs(cfg: Config, n=None, seed=0):
    """Random but valid inputs for every graph (index tensors from the real index rules)."""
    rng = np.random.default_rng(seed)
    n = n or cfg.model.num_points
    pts = rng.normal(size=(n, 3)).astype(np.float32) * 0.5 + np.array([0, 0, 2], np.float32)
    idx = cloud_inputs(pts, cfg, colors=rng.integers(0, 256, size=(n, 3)))
    C, h, w = cfg.model.channels, cfg.model.feature_height, cfg.model.feature_width
    ch = cfg.model.head_channels
    ex = {
        "image_encoder": {"image": rng.normal(size=(1, 3, cfg.model.image_height,
                                                     cfg.model.image_width)).astype(np.float32)},
        "point_encoder": dict({"points": pts[None]}, **{k: v[None] for k, v in idx.items()}),
        "fusion": {"point_features": rng.normal(size=(1, n, C)).astype(np.float32),
                   "f2d": np.abs(rng.normal(size=(1, C, h, w))).astype(np.float32),
                   "f3d_mimic": rng.normal(size=(1, C, h, w)).astype(np.float32)},
        "overlap": {"fused_p": rng.normal(size=(1, n // 3, C)).astype(np.float32),
                    "fused_q": rng.normal(size=(1, n // 4, C)).astype(np.float32)},
        "descriptors": {"fused_p": rng.normal(size=(1, n // 3, C)).astype(np.float32),
                        "fused_q": rng.normal(size=(1, n // 4, C)).astype(np.float32)},
        "aligned_overlap": {"head_p": rng.normal(size=(1, n // 3, ch)).astype(np.float32),
                            "head_q": rng.normal(size=(1, n // 4, ch)).astype(np.float32),
                            "near_p": np.abs(rng.normal(scale=0.2, size=(1, n // 3, 1))).astype(np.float32),
                            "near_q": np.abs(rng.normal(scale=0.2, size=(1, n // 4, 1))).astype(np.float32)},
    }
    if not cfg.model.aligned_overlap:
        del ex["aligned_overlap"]
    if not cfg.model.use_image:
        del ex["image_encoder"]
        ex["fusion"] = {"point_features": ex["fusion"]["point_features"]}
    return ex


def wrappers(net):
    w = {"point_encoder": _Points(net), "fusion": _Fusion(net), "overlap": _Overlap(net),
         "descriptors": _Descriptors(net)}
    if net.cfg.model.aligned_overlap:
        w["aligned_overlap"] = _AlignedOverlap(net)
    if net.cfg.model.use_image:
        w["image_encoder"] = _Image(net)
    return w


def export_graphs(net: ImLoveNet, out_dir: str):
    net.eval()
    cfg = net.cfg
    os.makedirs(out_dir, exist_ok=True)
    specs = graph_specs(cfg)
    ex = example_inputs(cfg)
    for name, mod in wrappers(net).items():
        fname, ins, outs = specs[name]
        args = tuple(torch.from_numpy(ex[name][i[0]]) for i in ins)
        dyn = {}
        for nm, _, shape in ins + outs:
            d = {ax: s for ax, s in enumerate(shape) if isinstance(s, str)}
            if d:
                dyn[nm] = d
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            torch.onnx.export(mod, args, os.path.join(out_dir, fname), input_names=[i[0] for i in ins],
                              output_names=[o[0] for o in outs], dynamic_axes=dyn, opset_version=OPSET,
                              dynamo=False, do_constant_folding=True)
    return specs


def torch_outputs(net, name, feeds):
    mod = wrappers(net)[name].eval()
    specs = graph_specs(net.cfg)
    with torch.no_grad():
        out = mod(*[torch.from_numpy(np.ascontiguousarray(feeds[i[0]])) for i in specs[name][1]])
    if not isinstance(out, (tuple, list)):
        out = (out,)
    return {o[0]: t.numpy() for o, t in zip(specs[name][2], out)}


def sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        h.update(f.read())
    return h.hexdigest()


def build_manifest(cfg: Config, specs, out_dir, model_name, training=None):
    graphs = {}
    for name, (fname, ins, outs) in specs.items():
        graphs[name] = {"file": fname, "sha256": sha256(os.path.join(out_dir, fname)),
                        "inputs": [{"name": n, "dtype": d, "shape": s} for n, d, s in ins],
                        "outputs": [{"name": n, "dtype": d, "shape": s} for n, d, s in outs]}
    return {
        "format": "imlove-model",
        "version": MANIFEST_VERSION,
        "model": model_name,
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "opset": OPSET,
        "uses_image": cfg.model.use_image,
        "graphs": graphs,
        "image": None if not cfg.model.use_image else {
            "width": cfg.model.image_width, "height": cfg.model.image_height, "channel_order": "RGB", "layout": "NCHW",
            "resize": f"bilinear (triangle filter, antialiased when downscaling: PIL Image.BILINEAR / "
                      f"image::imageops::FilterType::Triangle) of the whole 8-bit RGB image to exactly "
                      f"{cfg.model.image_width}x{cfg.model.image_height}, no crop, no letterbox",
            "normalisation": "x = (pixel / 255 - mean[c]) / std[c]",
            "mean": IMAGENET_MEAN, "std": IMAGENET_STD,
            "feature_map": {"width": cfg.model.feature_width, "height": cfg.model.feature_height,
                            "stride": cfg.model.feature_stride},
        },
        "points": {
            "num_points": cfg.model.num_points,
            "input_sampling": "a cloud with more than num_points points is reduced to FPS(cloud, num_points) "
                              "(FPS order); otherwise all points in file order. Coordinates: metres, float32, "
                              "in the cloud's own camera frame.",
            "channels": cfg.model.channels,
            "level_ratios": cfg.model.level_ratios,
            "level_sizes_for_num_points": cfg.model.level_sizes(),
            "level_size_rule": "M_0 = n (points of the cloud), M_l = ceil(M_{l-1} / level_ratios[l-1])",
            "knn": cfg.model.knn, "knn_rule": "k_l = min(knn[l-1], M_{l-1})", "interp_k": cfg.model.interp_k,
            "point_input": cfg.model.point_input,
            "normal_k": cfg.model.normal_k,
            "point_colors": cfg.model.point_colors,
            "index_rules": {
                "normals": "(normal_k > 0) for each input point: kNN(cloud, cloud, min(normal_k, n)) itself "
                           "included; float64 covariance about their mean (sum of outer products); unit "
                           "eigenvector of the smallest eigenvalue; negated when n . (-p) < 0 (towards the "
                           "sensor at the origin); float32. After a rigid move of the cloud the normals are "
                           "rotated with it, not re-estimated",
                "colors": "(point_colors) for each input point: float32 [r/255 - 0.5, g/255 - 0.5, b/255 - 0.5, 1] "
                          "of its 8-bit colour (the voxel average at the sampled index), or [0, 0, 0, 0] for every "
                          "point of a cloud without colours; kept through rigid moves",
                "squared_distance": "float32, dx*dx + dy*dy + dz*dz evaluated left to right, no FMA",
                "fps": "start at index 0; keep for each point the min squared distance to the selected set "
                       "(init +inf); next = argmax over all points, ties -> lowest index; m = min(m, n)",
                "knn": "for each query the k source points with the smallest squared distance, ascending, "
                       "ties -> lower source index; a query that is in the source set counts as its own neighbour",
                "fps{l}": "FPS(level_{l-1}, M_l), indices into level l-1; level_l = level_{l-1}[fps{l}]",
                "group{l}": "kNN(queries = level_l, sources = level_{l-1}, k_l), indices into level l-1",
                "interp{l}": "kNN(queries = level_{l-1}, sources = level_l, interp_k), indices into level l "
                             "(interpolation weights 1/(d_sq+1e-8), normalised, are computed in the graph)",
                "invariance": "indices are computed once per input cloud and reused for every iteration "
                              "(the cloud is re-encoded after rigid transformation with the same indices)",
            },
        },
        "inference": {
            "probability": "p = softmax(logits)[..., 1] = 1 / (1 + exp(l0 - l1)), float64",
            "stage1": {"threshold": cfg.inference.frustum_threshold, "min_points": cfg.inference.min_points_frustum,
                       "rule": "keep indices with p_frustum > threshold (ascending order); if fewer than "
                               "min(min_points, n), keep instead the min(min_points, n) points with the highest "
                               "p (stable: ties -> lower index), sorted ascending"},
            "stage2": {"threshold": cfg.inference.overlap_threshold, "min_points": cfg.inference.min_points_overlap,
                       "rule": "same rule on p_overlap within the stage-1 set (overlap.onnx gets fused[stage1] "
                               "of both clouds in ascending index order)"},
            "temperature": cfg.inference.temperature,
            "correspondence": "for each stage-2 src point i: a_ij = softmax_j(desc_s_i . desc_t_j / temperature) "
                              "over the stage-2 tgt points j (float64); target_i = sum_j a_ij * tgt_j with tgt "
                              "in its own (fixed) frame",
            "weight": "w_i = p_overlap of src point i (from overlap_logits of the current iteration)",
            "kabsch": "float64; w normalised to sum 1; cs = sum w s, ct = sum w target; H = sum w (s-cs)(t-ct)^T; "
                      "U S V^T = svd(H); d = -1 if det(V U^T) < 0 else 1; R = V diag(1,1,d) U^T; t = ct - R cs",
            "iterations": cfg.inference.iterations,
            "iteration": "src_0 = src; for it = 1..iterations: (it > 1: re-encode and re-fuse src_{it-1}, cast "
                         "to float32, same indices, same f2d/f3d_mimic); stage-1 on src_{it-1} (tgt stage-1 "
                         "computed once from iteration 1); overlap; correspondences; Kabsch -> [R|t]; "
                         "src_it = R src_{it-1} + t (float64); T = [R|t] T",
            "residual": "sum_i w_i |R s_i + t - target_i| / sum_i w_i of the last iteration",
            "directions": "both P->Q (src P, tgt Q) and Q->P (src Q, tgt P); the one with the lower residual "
                          "wins (ties -> P->Q); for Q->P the result is inv(T)",
            "output": "T (4x4) with T . P ~ Q",
            "aligned_overlap": None if not cfg.model.aligned_overlap else (
                "after the pipeline's final estimate T (T . P ~ Q): near_p_i = min_j |T p_i - q_j| and "
                "near_q_j = min_i |q_j - T p_i| over the network points of both clouds (float64, then float32); "
                "aligned_overlap.onnx(head_p, head_q of overlap.onnx on all network points of both clouds, near_p, "
                "near_q) -> p_overlap per point; predicted overlap: p > stage2.threshold"),
            "further_samples": "descriptors.onnx gives overlap.onnx's desc_p, desc_q, nearest_p, nearest_q alone "
                               "(for the matches of further samples)",
            "matches": "nearest_p[i] = argmax_j desc_p_i . desc_q_j, nearest_q[j] = argmax_i desc_q_j . desc_p_i "
                       "(ties -> lower index); the mutual matches are the pairs (i, nearest_p[i]) with "
                       "nearest_q[nearest_p[i]] = i",
        },
        "config": cfg.to_dict(),
        "training": training,
    }


def load_net(checkpoint, no_image=False):
    ck = torch.load(checkpoint, weights_only=False, map_location="cpu")
    cfg = Config.from_dict(ck["config"])
    net = ImLoveNet(cfg, pretrained=False)
    net.load_state_dict(ck["model"])
    net.eval()
    return net, ck


def check_onnx(net, out_dir, atol=1e-4, n_values=(None, 700)):
    """Max abs difference of each graph output, onnxruntime vs PyTorch (of an index output: the fraction
    that differ)."""
    import onnxruntime as ort
    specs = graph_specs(net.cfg)
    diffs = {}
    for n in n_values:
        ex = example_inputs(net.cfg, n=n, seed=1)
        for name, (fname, ins, outs) in specs.items():
            sess = ort.InferenceSession(os.path.join(out_dir, fname), providers=["CPUExecutionProvider"])
            got = sess.run([o[0] for o in outs], {i[0]: ex[name][i[0]] for i in ins})
            ref = torch_outputs(net, name, ex[name])
            for (o, _, _), g in zip(outs, got):
                # indices (the nearest descriptors): the fraction that differ
                d = float(np.mean(g != ref[o])) if g.dtype.kind == "i" else float(np.abs(g - ref[o]).max())
                key = f"{name}.{o}"
                diffs[key] = max(diffs.get(key, 0.0), d)
    return diffs


def write_fixture(net, triplet_dir, out_dir):
    """Inputs and PyTorch outputs (each graph + full inference) for the Rust parity test."""
    cfg = net.cfg
    os.makedirs(out_dir, exist_ok=True)
    files = {}

    def save(name, arr):
        np.save(os.path.join(out_dir, name + ".npy"), arr)
        files[name] = name + ".npy"

    P_raw, P_rgb = read_ply(os.path.join(triplet_dir, "P.ply"))
    Q_raw, Q_rgb = read_ply(os.path.join(triplet_dir, "Q.ply"))
    sp, sq = sample_input(P_raw, cfg.model.num_points), sample_input(Q_raw, cfg.model.num_points)
    P, Q = P_raw[sp], Q_raw[sq]
    save("P_sample_idx", sp)
    save("Q_sample_idx", sq)
    save("P", P)
    save("Q", Q)
    idx = {"P": cloud_inputs(P, cfg, None if P_rgb is None else P_rgb[sp]),
           "Q": cloud_inputs(Q, cfg, None if Q_rgb is None else Q_rgb[sq])}
    for c in ("P", "Q"):
        for k, v in idx[c].items():
            save(f"{c}_{k}", v)
    image = None
    feeds_img = {}
    if cfg.model.use_image:
        u8, _ = load_image(os.path.join(triplet_dir, "I.png"), cfg.model.image_width, cfg.model.image_height)
        save("image_u8", u8)
        image = normalise_image(u8)
        save("image", image)
        o = torch_outputs(net, "image_encoder", {"image": image})
        save("image_encoder.f2d", o["f2d"])
        save("image_encoder.f3d_mimic", o["f3d_mimic"])
        feeds_img = {"f2d": o["f2d"], "f3d_mimic": o["f3d_mimic"]}
    fused = {}
    for c, X in (("P", P), ("Q", Q)):
        o = torch_outputs(net, "point_encoder", dict({"points": X[None]}, **{k: v[None] for k, v in idx[c].items()}))
        save(f"point_encoder.features_{c}", o["features"])
        f = torch_outputs(net, "fusion", dict({"point_features": o["features"]}, **feeds_img))
        save(f"fusion.fused_{c}", f["fused"])
        save(f"fusion.frustum_logits_{c}", f["frustum_logits"])
        fused[c] = f
    r = register(net, P, Q, idx["P"], idx["Q"], image, details=True)
    stage1 = r.directions["p_to_q"].iterations[0].stages.stage1
    fp = fused["P"]["fused"][:, stage1.src]
    fq = fused["Q"]["fused"][:, stage1.tgt]
    save("overlap.fused_p", fp)
    save("overlap.fused_q", fq)
    o = torch_outputs(net, "overlap", {"fused_p": fp, "fused_q": fq})
    for k, v in o.items():
        save(f"overlap.{k}", v)
    if cfg.model.aligned_overlap:
        near_p, near_q = nearest_distances(P, Q, r.T)
        whole = torch_outputs(net, "overlap", {"fused_p": fused["P"]["fused"], "fused_q": fused["Q"]["fused"]})
        feeds = {"head_p": whole["head_p"], "head_q": whole["head_q"],
                 "near_p": near_p[None, :, None], "near_q": near_q[None, :, None]}
        save("aligned_overlap.near_p", feeds["near_p"])
        save("aligned_overlap.near_q", feeds["near_q"])
        for k, v in torch_outputs(net, "aligned_overlap", feeds).items():
            save(f"aligned_overlap.{k}", v)
    summary = {"direction": r.direction, "directions": {}}
    for dname, d in r.directions.items():
        its = []
        for k, it in enumerate((it.as_dict() for it in d.iterations), start=1):
            pre = f"infer.{dname}.it{k}"
            save(pre + ".T_step", it["T_step"])
            save(pre + ".T", it["T"])
            save(pre + ".stage1_src", it["stage1_src"])
            save(pre + ".stage2_src", it["stage2_src"])
            save(pre + ".stage2_tgt", it["stage2_tgt"])
            save(pre + ".weights", it["weights"])
            save(pre + ".targets", it["targets"])
            its.append({"residual": it["residual"], "T": it["T"].tolist(),
                        "n_stage1_src": int(len(it["stage1_src"])), "n_stage2_src": int(len(it["stage2_src"])),
                        "n_stage2_tgt": int(len(it["stage2_tgt"]))})
        save(f"infer.{dname}.stage1_tgt", d.iterations[0].stages.stage1.tgt)
        summary["directions"][dname] = {"residual": d.residual, "T": d.T.tolist(), "iterations": its}
    save("infer.T", r.T)
    summary["T"] = r.T.tolist()
    meta = {"format": "imlove-parity-fixture", "version": 1, "triplet": os.path.abspath(triplet_dir),
            "model": {"config": cfg.to_dict()}, "result": summary, "files": files,
            "notes": {"npy": "arrays are numpy .npy (little endian); index arrays int64; T float64 4x4",
                      "names": "'<graph>.<output>' = PyTorch output of that graph for the saved inputs; "
                               "'infer.<direction>.it<k>.*' = full inference, iteration k (1-based)",
                      "overlap_inputs": "overlap.fused_p/q = fusion.fused_P/Q at infer.p_to_q.it1.stage1_src / "
                                        "infer.p_to_q.stage1_tgt",
                      "aligned_overlap_inputs": "head_p/q of overlap.onnx on fusion.fused_P/Q (all points) and "
                                                "aligned_overlap.near_p/q, the distances under infer.T"}}
    with open(os.path.join(out_dir, "fixture.json"), "w") as f:
        json.dump(meta, f, indent=2)
    return meta


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m imlove.export")
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--out", help="model folder, e.g. models/imlove-kitchen")
    ap.add_argument("--name", help="model name (default: basename of --out)")
    ap.add_argument("--metrics", help="training metrics.json to embed as the training summary")
    ap.add_argument("--head-metrics", help="metrics.json of the after-registration overlap head's training "
                                           "(train --train-only aligned_overlap), embedded beside it")
    ap.add_argument("--keep-training", action="store_true",
                    help="re-export into a shipped model folder: keep its manifest's training summary (the "
                         "checkpoint then comes from `python -m imlove.recover` of that folder)")
    ap.add_argument("--parity-fixture", help="triplet folder to build a parity fixture from")
    ap.add_argument("--fixture-out", help="where to write the parity fixture")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    net, ck = load_net(args.checkpoint)
    if args.out:
        training, history = None, None
        if args.metrics:
            with open(args.metrics) as f:
                m = json.load(f)
            training = {k: m.get(k) for k in ("command", "train_data", "val_data", "train_triplets", "val_triplets",
                                              "machine", "elapsed_s", "epochs", "steps", "finished_utc",
                                              "identity", "best", "last")}
            st = ck.get("state", {})
            # a head trained on top of a checkpoint (train --init) carries that checkpoint's epoch
            training["checkpoint_epoch"] = st["init"]["epoch"] if st.get("init") else st.get("epoch")
        if args.head_metrics:
            with open(args.head_metrics) as f:
                m = json.load(f)
            training = training or {}
            training["aligned_overlap_head"] = {k: m.get(k) for k in ("command", "train_data", "val_data", "machine",
                                                                      "elapsed_s", "epochs", "steps", "finished_utc",
                                                                      "last")}
        if args.keep_training:
            with open(os.path.join(args.out, "manifest.json")) as f:
                old = json.load(f)
            training = old.get("training")
            history = old.get("reexports", []) + [{"utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                                                   "from_version": old.get("version"), "to_version": MANIFEST_VERSION,
                                                   "created_utc_before": old.get("created_utc")}]
        specs = export_graphs(net, args.out)
        diffs = check_onnx(net, args.out)
        man = build_manifest(net.cfg, specs, args.out, args.name or os.path.basename(args.out.rstrip("/")), training)
        man["export_check"] = {"max_abs_diff_onnxruntime_vs_torch": diffs}
        if history:
            man["reexports"] = history
        with open(os.path.join(args.out, "manifest.json"), "w") as f:
            json.dump(man, f, indent=2)
        print(json.dumps(diffs, indent=1))
        worst = max(diffs.values())
        print(f"exported to {args.out}; worst max-abs diff {worst:.2e}")
        if worst > 1e-4:
            raise SystemExit("export check failed: diff > 1e-4")
    if args.parity_fixture:
        out = args.fixture_out or os.path.join(args.out or ".", "parity-fixture")
        meta = write_fixture(net, args.parity_fixture, out)
        print(f"parity fixture ({len(meta['files'])} arrays + fixture.json) in {out}")


if __name__ == "__main__":
    main()
