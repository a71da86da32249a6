"""The verifier: which of a pair's candidate transforms is right, and how sure that is.

`imlove eval` writes each pair's robust candidates with their evidence: the match sets' inlier
fractions and counts, each set measured on its own; the overlap the candidate makes of the clouds
at 7.5 and 2.5 cm; the agreement of normals and colours where they meet; the spread of the
inliers; how many other candidates agree with it; the pooled matches' fraction, and whether it is
the highest of the pair's (the pooled rule's choice). Not its rotation, so that the clouds' frame does
not matter. This module turns the evidence into features, fits a logistic regression
P(right | features) over every validation domain together (the verifier, which chooses among a
pair's candidates), then a second one on the chosen candidates alone, their features and the
verifier's logit (the confidence, which says how sure the choice is across pairs), and measures
both:

  python -m imlove.verifier OUT/DOMAIN ... [--rust]

Each argument is an eval output folder (or its pairs.jsonl); its domain is the folder's name.
It prints, per domain, the recall of the kept candidate (what the run chose), of the verifier's
choice fitted on the other domains only (leave one domain out: every run of the same split, e.g.
its moved copy, is left out too) and on all, of the best candidate
(the ceiling), and the confidence's AUROC (both models fitted on the other domains); with --rust,
the fitted weights as the Rust constants of src/pipeline/verification.rs.
"""
from __future__ import annotations

import argparse
import json
import math
import re
from pathlib import Path

import numpy as np

#: The features, in the order of the weights (src/pipeline/verification.rs computes the same).
FEATURES = [
    "learned",
    "fpfh",
    "log_learned_inliers",
    "log_fpfh_inliers",
    "overlap",
    "tight_overlap",
    "sharpness",
    "normal_agreement",
    "colour_difference",
    "inlier_spread",
    "inlier_thickness",
    "agreement",
    "pooled",
    "pooled_best",
    "log_photo_support",
]

#: Features a pair may lack (clouds without colour): filled with the fit's mean, so that they
#: weigh nothing.
OPTIONAL = {"colour_difference", "log_photo_support"}

#: Two candidates agree when they differ by less than this rotation (degrees) and translation (m).
AGREE_DEG, AGREE_M = 10.0, 0.2
#: Registration recall's thresholds.
RRE_DEG, RTE_M = 15.0, 0.3
#: L2 penalty of the fit (on standardised features).
L2 = 1e-2


def success(errors: dict) -> bool:
    return errors["rre_deg"] < RRE_DEG and errors["rte_m"] < RTE_M


def relative_motion(a, b) -> tuple[float, float]:
    """Rotation angle (degrees) and translation distance between two 4x4 transforms."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    r = a[:3, :3].T @ b[:3, :3]
    angle = math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(r) - 1.0) / 2.0))))
    return angle, float(np.linalg.norm(a[:3, 3] - b[:3, 3]))


def agrees(a, b) -> bool:
    angle, distance = relative_motion(a, b)
    return angle < AGREE_DEG and distance < AGREE_M


def clouds_evidence(e: dict) -> list[float]:
    """What a candidate makes of the clouds themselves (FEATURES' overlap to colour_difference):
    the loose and tight overlaps, their ratio, the normals' agreement and the colour difference."""
    ov = e["overlap"]
    return [
        ov,
        e["tight_overlap"],
        e["tight_overlap"] / ov if ov > 0 else 0.0,
        e["normal_agreement"],
        np.nan if e.get("colour_difference") is None else e["colour_difference"],
    ]


def features(candidates: list[dict]) -> np.ndarray:
    """One row of FEATURES per candidate of a pair."""
    rows = []
    for i, c in enumerate(candidates):
        e = c["evidence"]
        agree = sum(
            1
            for j, o in enumerate(candidates)
            if j != i and agrees(c["transform"], o["transform"])
        )
        rows.append([
            e.get("learned") or 0.0,
            e.get("fpfh") or 0.0,
            math.log1p(e.get("learned_inliers") or 0),
            math.log1p(e.get("fpfh_inliers") or 0),
            *clouds_evidence(e),
            e["inlier_spread"],
            e["inlier_thickness"],
            float(agree),
            e["pooled"],
            float(e["pooled"] >= max(o["evidence"]["pooled"] for o in candidates)),
            np.nan if e.get("photo_support") is None else math.log1p(e["photo_support"]),
        ])
    return np.asarray(rows, float)


def read_domain(path: Path) -> list[dict]:
    """The records with candidates of one eval output (folder or pairs.jsonl)."""
    f = path / "pairs.jsonl" if path.is_dir() else path
    recs = [json.loads(line) for line in f.read_text().splitlines() if line.strip()]
    return [r for r in recs if r.get("candidates")]


Model = tuple[np.ndarray, float, np.ndarray, np.ndarray]


def fit(x: np.ndarray, y: np.ndarray, l2: float = L2, steps: int = 50) -> Model:
    """Logistic regression by Newton's method on standardised features: (w, b, mean, scale) with
    P(y=1 | x) = sigmoid(((x - mean) / scale) @ w + b)."""
    z, mean, scale = standardise(x)
    z = np.hstack([z, np.ones((len(x), 1))])
    w = np.zeros(z.shape[1])
    reg = np.full(z.shape[1], l2 * len(x))
    reg[-1] = 0.0
    for _ in range(steps):
        p = 1.0 / (1.0 + np.exp(-(z @ w)))
        grad = z.T @ (p - y) + reg * w
        hess = (z * (p * (1 - p))[:, None]).T @ z + np.diag(reg)
        step = np.linalg.solve(hess, grad)
        w -= step
        if np.abs(step).max() < 1e-10:
            break
    return w[:-1], float(w[-1]), mean, scale


def standardise(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x standardised, mean, scale); a missing value takes the mean, a feature missing
    everywhere (e.g. no photo in any pair) weighs nothing: mean 0, scale 1."""
    all_missing = np.isnan(x).all(0)
    mean = np.where(all_missing, 0.0, np.nanmean(np.where(all_missing, 0.0, x), 0))
    x = np.where(np.isnan(x), mean, x)
    scale = x.std(0)
    scale[scale == 0] = 1.0
    return (x - mean) / scale, mean, scale


def fit_ranking(pairs: list[tuple[np.ndarray, np.ndarray]], l2: float = L2, steps: int = 50) -> Model:
    """The verifier as a ranking: a conditional logit over each pair's candidates (the softmax of
    their scores should put the pair's right candidates first; pairs with none right, or all,
    teach nothing), fitted by Newton's method on standardised features; then a bias on its
    score, fitted over every candidate, so that sigmoid(score + bias) is on the scale of P(right).
    The choice, the argmax of the score, is the ranking's."""
    z_all, mean, scale = standardise(np.vstack([x for x, _ in pairs]))
    bounds = np.cumsum([0] + [len(x) for x, _ in pairs])
    groups = [
        (z_all[a:b], y / y.sum())
        for (a, b), (_, y) in zip(zip(bounds, bounds[1:]), pairs)
        if 0 < y.sum() < len(y)
    ]
    w = np.zeros(z_all.shape[1])
    reg = l2 * len(groups)
    for _ in range(steps):
        grad, hess = reg * w, reg * np.eye(len(w))
        for z, target in groups:
            s = z @ w
            p = np.exp(s - s.max())
            p /= p.sum()
            grad += z.T @ (p - target)
            m = p @ z
            hess += (z * p[:, None]).T @ z - np.outer(m, m)
        step = np.linalg.solve(hess, grad)
        w -= step
        if np.abs(step).max() < 1e-10:
            break
    # The bias alone is fitted (the ranking's scale kept, so that no fit can turn its order).
    score, y_all = z_all @ w, np.concatenate([y for _, y in pairs])
    b = 0.0
    for _ in range(steps):
        p = 1.0 / (1.0 + np.exp(-(score + b)))
        step = (p - y_all).sum() / max((p * (1 - p)).sum(), 1e-12)
        b -= step
        if abs(step) < 1e-10:
            break
    return w, float(b), mean, scale


def probability(x: np.ndarray, model) -> np.ndarray:
    w, b, mean, scale = model
    x = np.where(np.isnan(x), mean, x)
    return 1.0 / (1.0 + np.exp(-(((x - mean) / scale) @ w + b)))


def auroc(pos: list[float], neg: list[float]) -> float | None:
    """P(a positive scores above a negative), ties counting half."""
    if not pos or not neg:
        return None
    pos_a, neg_a = np.asarray(pos)[:, None], np.asarray(neg)[None, :]
    return float(((pos_a > neg_a).sum() + 0.5 * (pos_a == neg_a).sum()) / (len(pos) * len(neg)))


#: The verifier's probability is clipped to [LOGIT_CLIP, 1 - LOGIT_CLIP] before its logit.
LOGIT_CLIP = 1e-9


def logit(p: float) -> float:
    p = min(max(p, LOGIT_CLIP), 1.0 - LOGIT_CLIP)
    return math.log(p / (1.0 - p))


def chosen(recs: list[dict], model) -> tuple[np.ndarray, np.ndarray]:
    """The confidence's rows: per pair, the verifier's choice's features and logit, and whether
    it is right."""
    xs, ys = [], []
    for r in recs:
        row, k = choice_row(r["candidates"], model)
        xs.append(row)
        ys.append(float(success(r["candidates"][k]["errors"])))
    return np.asarray(xs), np.asarray(ys)


def choice_row(candidates: list[dict], verifier: Model) -> tuple[np.ndarray, int]:
    """The verifier's choice among a pair's candidates: the confidence's row (its features and the
    verifier's logit) and its index."""
    x = features(candidates)
    p = probability(x, verifier)
    k = int(np.argmax(p))
    return np.append(x[k], logit(float(p[k]))), k


def kept_row(record: dict, verifier: Model) -> np.ndarray | None:
    """The confidence's row of the estimate a record kept: its candidate's features and the
    verifier's logit (None without candidates). On a moved pair registered in the frames found for
    its sensors the candidates are recorded in the clouds' own frames, so that the agreement
    feature (translations within AGREE_M) can differ from the pipeline's."""
    candidates = record.get("candidates") or []
    k = next((i for i, c in enumerate(candidates) if c.get("kept")), None)
    if k is None:
        return None
    x = features(candidates)
    return np.append(x[k], logit(float(probability(x[k : k + 1], verifier)[0])))


def fit_masked(x: np.ndarray, y: np.ndarray, used: list[int], l2: float = L2) -> Model:
    """`fit` on the columns `used` alone, as a model over every column: the others weigh nothing
    (weight 0, mean 0, scale 1), so that the Rust side needs no other features."""
    w, b, mean, scale = fit(x[:, used], y, l2)

    def full(values: np.ndarray, fill: float) -> np.ndarray:
        out = np.full(x.shape[1], fill)
        out[used] = values
        return out

    return full(w, 0.0), b, full(mean, 0.0), full(scale, 1.0)


#: Where the shipped models are written (`rust_constants`).
SHIPPED = Path(__file__).resolve().parents[2] / "src" / "pipeline" / "verification.rs"


def shipped(name: str, source: Path = SHIPPED) -> Model:
    """A shipped model (`VERIFIER` or `CONFIDENCE`) read back from its Rust constant."""
    body = re.search(rf"pub const {name}: Logistic<\w+> = Logistic \{{(.*?)\}};", source.read_text(), re.S)
    if body is None:
        raise ValueError(f"{source}: no constant {name}")

    def array(key: str) -> np.ndarray:
        values = re.search(rf"{key}: \[(.*?)\]", body[1], re.S)[1]
        return np.array([float(v) for v in values.split(",") if v.strip()])

    bias = float(re.search(r"bias: ([-+\d.e]+)", body[1])[1])
    return array("weights"), bias, array("mean"), array("scale")


def fit_both(domains: dict[str, list[dict]], ranking: bool = False) -> tuple[Model, Model]:
    """The verifier fitted on every candidate of `domains` (as a ranking of each pair's candidates,
    `fit_ranking`, or as a classifier of each candidate on its own, `fit`), and the confidence on
    its choices."""
    verifier = fit_ranking(pairs_of(domains)) if ranking else fit(*stack(domains))
    rows = [chosen(recs, verifier) for recs in domains.values()]
    return verifier, fit(np.vstack([x for x, _ in rows]), np.concatenate([y for _, y in rows]))


def confident(recs: list[dict], models: tuple[Model, Model]) -> list[tuple[bool, float]]:
    """Per pair: whether the verifier's choice is right, and the confidence in it."""
    x, y = chosen(recs, models[0])
    return list(zip((bool(v) for v in y), (float(p) for p in probability(x, models[1]))))


def pairs_of(domains: dict[str, list[dict]]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per pair: its candidates' features and whether each is right."""
    return [
        (features(r["candidates"]), np.asarray([float(success(c["errors"])) for c in r["candidates"]]))
        for recs in domains.values()
        for r in recs
    ]


def stack(domains: dict[str, list[dict]]) -> tuple[np.ndarray, np.ndarray]:
    """Every candidate's features and whether it is right, over every pair of `domains`."""
    pairs = pairs_of(domains)
    return np.vstack([x for x, _ in pairs]), np.concatenate([y for _, y in pairs])


def report(domains: dict[str, list[dict]], ranking: bool = False) -> tuple[str, object]:
    """The per-domain table and the models fitted on every domain."""
    full = fit_both(domains, ranking)
    lines = [f"{'domain':28s} {'pairs':>5s} {'kept':>6s} {'lodo':>6s} {'all':>6s} {'best':>6s} {'auroc':>6s}"]
    pooled = []
    for name, recs in domains.items():
        # Leave out every copy of the split (e.g. moved/X with X): they are the same pairs.
        others = {k: v for k, v in domains.items() if split_of(k) != split_of(name)}
        lodo = confident(recs, fit_both(others, ranking)) if others else []
        _, mine = chosen(recs, full[0])
        pooled.extend(lodo)
        kept = np.mean([success(r["errors"]) for r in recs])
        best = np.mean([any(success(c["errors"]) for c in r["candidates"]) for r in recs])
        a = auroc([p for ok, p in lodo if ok], [p for ok, p in lodo if not ok])
        pct = lambda v: f"{100 * v:6.1f}"  # noqa: E731
        lines.append(
            f"{name:28s} {len(recs):5d} {pct(kept)} {pct(np.mean([ok for ok, _ in lodo]))} "
            f"{pct(np.mean(mine))} {pct(best)} "
            + (f"{a:6.3f}" if a is not None else "     -")
        )
    a = auroc([p for ok, p in pooled if ok], [p for ok, p in pooled if not ok])
    lines.append(f"leave-one-domain-out confidence AUROC over all pairs: {a:.3f}" if a is not None else "")
    return "\n".join(lines), full


def without_photo(candidates: list[dict]) -> list[dict]:
    """A pair's candidates as the pipeline first judges them under a photo gate: no photo-pose
    candidates (at any field of view), no photo support."""
    return [
        {**c, "evidence": {**c["evidence"], "photo_support": None}}
        for c in candidates
        if not c["source"].startswith("photo-pose")
    ]


def gate_table(domains: dict[str, list[dict]], models: tuple[Model, Model], gates: list[float]) -> str:
    """Per domain and gate: RR% when the photo pose is computed only where the confidence without
    it is under the gate, and the % of pairs it is computed on (records made with it always)."""
    lines = [f"{'photo gate: RR% / computed%':28s} " + " ".join(f"{g:>10g}" for g in gates)]
    for name, recs in domains.items():
        first = confident([{"candidates": without_photo(r["candidates"])} for r in recs], models)
        always = confident(recs, models)
        cells = []
        for g in gates:
            ok = [a if conf < g else f for (f, conf), (a, _) in zip(first, always)]
            computed = sum(conf < g for _, conf in first)
            cells.append(f"{100 * np.mean(ok):5.1f}/{100 * computed / len(recs):3.0f}")
        lines.append(f"{name:28s} " + " ".join(f"{c:>10s}" for c in cells))
    return "\n".join(lines)


def split_of(name: str) -> str:
    """The split a run is of: its folder's name (runs of one split in several settings share it)."""
    return name.rsplit("/", 1)[-1]


def rust_constant(name: str, model: Model) -> str:
    """A model as the Rust constant `name` of src/pipeline/verification.rs."""
    arr = lambda v: "[" + ", ".join(f"{x:.6}" for x in v) + "]"  # noqa: E731
    n = {"VERIFIER": "FEATURES", "CONFIDENCE": "CONFIDENCE_FEATURES"}[name]
    w, b, mean, scale = model
    return (
        f"pub const {name}: Logistic<{n}> = Logistic {{ mean: {arr(mean)}, scale: {arr(scale)}, "
        f"weights: {arr(w)}, bias: {b:.6} }};"
    )


def rust_constants(models: tuple[Model, Model]) -> str:
    return "\n".join(rust_constant(name, m) for name, m in zip(("VERIFIER", "CONFIDENCE"), models))


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m imlove.verifier", description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", type=Path, help="eval output folders (domain = folder name)")
    ap.add_argument("--ranking", action="store_true",
                    help="fit the verifier as a ranking of each pair's candidates (a conditional logit)")
    ap.add_argument("--rust", action="store_true", help="print the weights fitted on every run as Rust constants")
    ap.add_argument("--gates", type=lambda v: [float(x) for x in v.split(",")], default=None,
                    help="comma-separated photo gates to tabulate (records made with --photo-gate 1)")
    args = ap.parse_args(argv)
    domains = {}
    for p in args.runs:
        name = (p if p.is_dir() else p.parent).name
        if p.is_dir() and p.parent.name not in ("", "."):
            name = f"{p.parent.name}/{name}"
        domains[name] = read_domain(p)
    table, full = report(domains, args.ranking)
    print(table)
    if args.gates:
        print(gate_table(domains, full, args.gates))
    if args.rust:
        print(rust_constants(full))


if __name__ == "__main__":
    main()
