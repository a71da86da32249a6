"""A PyTorch checkpoint recovered from a shipped model folder (its ONNX graphs and manifest).

Training runs live outside the repo and do not always survive; the shipped ONNX graphs do. This
rebuilds the network from the manifest's config and reads every weight back from the graphs, so a
shipped model can be fine-tuned (`train --init`) or re-exported without its run folder.

  python -m imlove.recover --model models/imlove-kitchen-b --out runs/kitchen-b/selected.pt

How: the exporter renames or transposes some weights (a Linear's weight becomes an anonymous MatMul
initializer). So each tensor of a fresh network is first filled with distinct random values and
exported; each initializer of that export is then found among the tensors by value (as is, or
transposed). The shipped graph's initializer at the same place (node, input) gives the tensor's trained value.
The result is checked by exporting it again: every initializer must equal the shipped one bit for bit.
Tensors no graph holds (batch-norm statistics of an unused branch) keep their fresh initialisation
and are listed.

Models with an image encoder: the exporter folds every batch norm of the image encoder into the
convolution before it (w' = w * gamma / sqrt(var + eps), b' = beta - mean * gamma / sqrt(var + eps)),
and a folded weight cannot be split back into its parts. Those batch norms are recovered folded:
gamma = 1, mean = 0 and var = 1 - eps (so that the fold divides by exactly 1), the folded weight in
the convolution and the folded bias in beta. The network computes the same function in inference,
and its export is the shipped graph bit for bit. The checkpoint says so (`folded_norms`), and
`train --init` then keeps those norms in inference mode (they hold no statistics to normalise by);
the image encoder's head after the backbone, whose norms trained in batch mode, fine-tunes with
them fixed.
"""
from __future__ import annotations

import argparse
import json
import os
import tempfile

import numpy as np
import onnx
import torch
from onnx import numpy_helper

from .config import Config
from .export import export_graphs
from .model import ImLoveNet


def _initializers(folder: str, fname: str) -> dict[tuple[int, int], np.ndarray]:
    """The graph's initializers by where they are used: (node index, input index). Names are not
    kept from one export to the next (anonymous MatMul weights; equal tensors merged into one), the
    order of the nodes is."""
    g = onnx.load(os.path.join(folder, fname)).graph
    init = {i.name: numpy_helper.to_array(i) for i in g.initializer}
    # the exporter merges equal tensors by Identity nodes over one of them: follow and skip those
    nodes = []
    for node in g.node:
        if node.op_type == "Identity" and node.input[0] in init:
            init[node.output[0]] = init[node.input[0]]
        else:
            nodes.append(node)
    return {(n, j): init[x] for n, node in enumerate(nodes) for j, x in enumerate(node.input) if x in init}


def _manifest(folder: str) -> dict:
    with open(os.path.join(folder, "manifest.json")) as f:
        return json.load(f)


def _graph_files(man: dict) -> list[str]:
    return [g["file"] for g in man["graphs"].values()]


class RecoveryError(RuntimeError):
    pass


def _folded_norms(net: ImLoveNet) -> dict[str, torch.nn.BatchNorm2d]:
    """The image encoder's batch norms (the exporter folds each into its convolution), by key prefix."""
    if net.image_encoder is None:
        return {}
    return {f"image_encoder.{n}.": m for n, m in net.image_encoder.named_modules()
            if isinstance(m, torch.nn.BatchNorm2d)}


def _unit_folded_norms(net: ImLoveNet) -> set[str]:
    """Sets each folded batch norm to divide by exactly 1 (gamma 1, mean 0, var 1 - eps) and returns
    the keys so fixed: their fold leaves the convolution's weight as it is and makes beta its bias."""
    fixed = set()
    with torch.no_grad():
        for prefix, m in _folded_norms(net).items():
            m.weight.fill_(1.0)
            m.running_mean.zero_()
            m.running_var.fill_(1.0 - m.eps)
            if float(torch.sqrt(m.running_var[:1] + m.eps)) != 1.0:
                raise RecoveryError(f"{prefix}: var + eps does not round to 1 (eps {m.eps})")
            fixed |= {prefix + "weight", prefix + "running_mean", prefix + "running_var"}
    return fixed


def _fingerprint(net: ImLoveNet, seed: int = 0) -> dict[str, np.ndarray]:
    """Fill every float tensor with distinct values (the folded batch norms' scales and statistics
    with unit ones); returns the distinct ones by state-dict key."""
    g = torch.Generator().manual_seed(seed)
    marks = {}
    with torch.no_grad():
        for k, t in net.state_dict(keep_vars=True).items():
            if t.is_floating_point() and t.numel() > 0:
                t.copy_(torch.randn(t.shape, generator=g) + 3.0)
                marks[k] = t.detach().numpy().copy()
    for k in _unit_folded_norms(net):
        del marks[k]
    return marks


def _locate(marks: dict[str, np.ndarray], arr: np.ndarray):
    """(key, transposed) of the tensor whose fingerprint this initializer is, or None."""
    for k, v in marks.items():
        if v.size != arr.size:
            continue
        if v.shape == arr.shape and np.array_equal(v, arr):
            return k, False
        if v.ndim == 2 and v.T.shape == arr.shape and np.array_equal(v.T, arr):
            return k, True
    return None


def recover(model_dir: str) -> tuple[ImLoveNet, dict]:
    """The network with the shipped weights (the image encoder's batch norms folded), and
    {"manifest", "recovered": count, "missing": keys}."""
    man = _manifest(model_dir)
    cfg = Config.from_dict(man["config"])
    files = _graph_files(man)
    probe = ImLoveNet(cfg, pretrained=False).eval()
    marks = _fingerprint(probe)
    found: dict[str, np.ndarray] = {}
    with tempfile.TemporaryDirectory() as tmp:
        export_graphs(probe, tmp)
        for fname in files:
            shipped = _initializers(model_dir, fname)
            for slot, arr in _initializers(tmp, fname).items():
                hit = _locate(marks, arr)
                if hit is None:
                    continue  # a constant of the graph, not a weight
                if slot not in shipped:
                    raise RecoveryError(f"{fname}: the shipped graph has no weight at node {slot[0]} input "
                                        f"{slot[1]} (exported by another version of the code?)")
                key, transposed = hit
                value = shipped[slot].T if transposed else shipped[slot]
                if key in found and not np.array_equal(found[key], value):
                    raise RecoveryError(f"{key}: two graphs hold different values")
                found[key] = value
    net = ImLoveNet(cfg, pretrained=False).eval()
    _unit_folded_norms(net)
    sd = net.state_dict()
    for k, v in found.items():
        sd[k] = torch.from_numpy(np.array(v)).to(sd[k].dtype)
    net.load_state_dict(sd)
    missing = sorted(k for k in marks if k not in found)
    return net, {"manifest": man, "missing": missing, "recovered": len(found)}


def verify(net: ImLoveNet, model_dir: str) -> int:
    """Export again and compare every initializer with the shipped graphs; returns how many were compared."""
    n = 0
    with tempfile.TemporaryDirectory() as tmp:
        export_graphs(net, tmp)
        for fname in _graph_files(_manifest(model_dir)):
            shipped, again = _initializers(model_dir, fname), _initializers(tmp, fname)
            if shipped.keys() != again.keys():
                raise RecoveryError(f"{fname}: the re-export has other initializers")
            for slot, arr in shipped.items():
                if arr.shape != again[slot].shape or not np.array_equal(arr, again[slot]):
                    raise RecoveryError(f"{fname}: the weight at node {slot[0]} input {slot[1]} differs after recovery")
                n += 1
    return n


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m imlove.recover", description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", required=True, help="shipped model folder, e.g. models/imlove-kitchen-b")
    ap.add_argument("--out", required=True, help="checkpoint to write (train --init takes it)")
    ap.add_argument("--drop", action="append", default=[],
                    help="leave tensors whose key starts with this prefix at a fresh initialisation "
                         "(e.g. aligned_overlap to retrain that head); repeatable")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    try:
        net, info = recover(args.model)
        n = verify(net, args.model)
    except (RecoveryError, OSError, KeyError) as e:
        raise SystemExit(f"imlove.recover: {e}")
    man = info["manifest"]
    sd = net.state_dict()
    if args.drop:
        fresh = ImLoveNet(net.cfg, pretrained=False).state_dict()
        for k in sd:
            if any(k.startswith(p) for p in args.drop):
                sd[k] = fresh[k]
    epoch = (man.get("training") or {}).get("checkpoint_epoch")
    # train --init keeps the folded norms in inference mode (see ImLoveNet.freeze_image_norms)
    state = {"epoch": epoch, "recovered_from": os.path.abspath(args.model), "dropped": args.drop,
             "folded_norms": net.image_encoder is not None}
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    torch.save({"model": sd, "config": man["config"], "state": state}, args.out)
    print(f"{args.model}: {info['recovered']} tensors recovered, {n} initializers identical after re-export"
          + (f"; not in any graph (fresh): {', '.join(info['missing'])}" if info["missing"] else "")
          + f"; wrote {args.out}")


if __name__ == "__main__":
    main()
