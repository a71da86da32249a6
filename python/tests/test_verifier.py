"""The verifier's features and fit (python -m imlove.verifier)."""
import math

import numpy as np

from imlove import verifier as V


def candidate(t, learned=0.1, fpfh=0.05, overlap=0.2, tight=0.1, colour=0.1, rre=2.0):
    T = np.eye(4)
    T[:3, 3] = t
    return {
        "transform": T.tolist(),
        "errors": {"rre_deg": rre, "rte_m": 0.05},
        "evidence": {
            "learned": learned, "learned_inliers": 20, "fpfh": fpfh, "fpfh_inliers": None,
            "overlap": overlap, "tight_overlap": tight, "normal_agreement": 0.9,
            "colour_difference": colour, "pooled": 0.1, "inlier_spread": 0.5, "inlier_thickness": 0.1,
            "rotation_deg": 3.0,
        },
    }


def test_features_count_agreeing_candidates_and_fill_what_is_missing():
    # Two candidates 10 cm apart agree (< 10 deg, < 0.2 m); the third, 1 m away, agrees with none.
    cs = [candidate([0, 0, 0]), candidate([0.1, 0, 0], colour=None), candidate([1.0, 0, 0], overlap=0.0)]
    x = V.features(cs)
    col = {name: x[:, k] for k, name in enumerate(V.FEATURES)}
    assert list(col["agreement"]) == [1.0, 1.0, 0.0]
    assert math.isclose(col["log_learned_inliers"][0], math.log(21.0))
    assert col["log_fpfh_inliers"][0] == 0.0
    assert math.isclose(col["sharpness"][0], 0.5) and col["sharpness"][2] == 0.0
    assert math.isnan(col["colour_difference"][1])
    assert list(col["pooled_best"]) == [1.0, 1.0, 1.0]


def test_the_fit_separates_what_the_features_separate_and_ignores_missing_values():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(400, 3))
    y = (x[:, 0] - 0.5 * x[:, 1] > 0).astype(float)
    x[::7, 2] = np.nan
    model = V.fit(x, y)
    w = model[0]
    assert w[0] > 1.0 and w[1] < -0.3 and abs(w[2]) < 0.5
    p = V.probability(x, model)
    assert V.auroc(list(p[y == 1]), list(p[y == 0])) > 0.97
    # A missing value weighs nothing: the probability is that of the feature's mean.
    probe = np.array([[0.3, 0.2, np.nan], [0.3, 0.2, model[2][2]]])
    a, b = V.probability(probe, model)
    assert math.isclose(a, b)


def test_auroc_counts_ties_half():
    assert V.auroc([0.9, 0.5], [0.5, 0.1]) == (1 + 1 + 0.5 + 1) / 4
    assert V.auroc([0.5], []) is None


def test_the_confidence_is_fitted_on_the_verifiers_choices():
    # Per pair: a right candidate with more overlap and a wrong one; the last pairs' right one is
    # not chosen (the verifier cannot tell), so the confidence has failures to learn from.
    rng = np.random.default_rng(1)
    recs = []
    for i in range(60):
        good = candidate([0, 0, 0], overlap=0.3 + 0.1 * rng.random(), rre=2.0)
        bad = candidate([1, 0, 0], overlap=0.1 * rng.random(), rre=40.0)
        recs.append({"candidates": [good, bad] if i < 40 else [candidate([0, 0, 0], overlap=0.0, rre=2.0), bad]})
    verifier, conf = V.fit_both({"a": recs})
    x, y = V.chosen(recs, verifier)
    assert x.shape == (60, len(V.FEATURES) + 1) and y[:40].all()
    p = V.probability(V.features(recs[0]["candidates"]), verifier)
    assert p.argmax() == 0 and math.isclose(x[0, -1], math.log(p[0] / (1 - p[0])), rel_tol=1e-6), (x[0, -1], p)
    scored = V.confident(recs, (verifier, conf))
    assert [ok for ok, _ in scored] == [bool(v) for v in y]
    assert V.logit(1.0) == V.logit(1.0 - V.LOGIT_CLIP) and math.isfinite(V.logit(0.0))


def test_the_gate_table_takes_the_photo_only_under_the_gate():
    # One pair: a wrong candidate and a right photo-pose one the photo supports. The verifier
    # weighs only the photo support; the confidence is 0.5 whatever the candidate.
    wrong = candidate([1, 0, 0], rre=40.0)
    photo = {**candidate([0, 0, 0]), "source": "photo-pose"}
    photo["evidence"] = {**photo["evidence"], "photo_support": 30}
    wrong = {**wrong, "source": "fpfh", "evidence": {**wrong["evidence"], "photo_support": 0}}
    n = len(V.FEATURES)
    w = np.zeros(n)
    w[V.FEATURES.index("log_photo_support")] = 1.0
    verifier = (w, 0.0, np.zeros(n), np.ones(n))
    conf = (np.zeros(n + 1), 0.0, np.zeros(n + 1), np.ones(n + 1))
    table = V.gate_table({"d": [{"candidates": [wrong, photo]}]}, (verifier, conf), [0.4, 0.6])
    assert table.splitlines()[1].split()[1:] == ["0.0/", "0", "100.0/100"]


def test_the_ranking_orders_each_pairs_candidates_where_a_classifier_is_misled():
    # Half the pairs have three right candidates with a high feature 1 and a low feature 0; in
    # the other half one right candidate has the higher feature 0 and its two wrong rivals the
    # higher feature 1. A classifier of single candidates learns that feature 1 means right and
    # picks a wrong rival; the ranking learns from the second kind only (the first teaches
    # nothing about order) and picks the right one in every pair.
    rng = np.random.default_rng(2)
    pairs = []
    for i in range(80):
        if i % 2 == 0:
            x, y = np.column_stack([rng.normal(-2, 0.3, 3), rng.normal(1.0, 0.1, 3)]), np.ones(3)
        else:
            x, y = np.array([[1.0, 0.0], [0.0, 0.5], [0.0, 0.5]]) + rng.normal(0, 0.1, (3, 2)), np.array([1.0, 0, 0])
        pairs.append((x, y))

    def right_chosen(model):
        return np.mean([y[np.argmax(V.probability(x, model))] for x, y in pairs[1::2]])

    assert right_chosen(V.fit(np.vstack([x for x, _ in pairs]), np.concatenate([y for _, y in pairs]))) < 0.5
    ranking = V.fit_ranking(pairs)
    assert right_chosen(ranking) == 1.0
    # Its bias puts the mean probability at the rate of right candidates.
    p = np.concatenate([V.probability(x, ranking) for x, _ in pairs])
    assert math.isclose(p.mean(), 2 / 3, rel_tol=1e-6)


def test_a_shipped_model_reads_back_what_its_rust_constant_writes(tmp_path):
    rng = np.random.default_rng(2)
    model = (rng.normal(size=16), -1.25, rng.normal(size=16), rng.random(16) + 0.5)
    source = tmp_path / "verification.rs"
    source.write_text("// the shipped models\n" + V.rust_constant("CONFIDENCE", model) + "\n")
    w, b, mean, scale = V.shipped("CONFIDENCE", source)
    assert np.allclose(w, model[0], rtol=1e-5) and b == -1.25
    assert np.allclose(mean, model[2], rtol=1e-5) and np.allclose(scale, model[3], rtol=1e-5)
    # The repo's own constants: one weight per feature.
    assert len(V.shipped("VERIFIER")[0]) == len(V.FEATURES)
    assert len(V.shipped("CONFIDENCE")[0]) == len(V.FEATURES) + 1


def test_a_fit_on_some_columns_gives_the_others_no_weight():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(300, 3))
    y = (x[:, 0] + x[:, 2] > 0).astype(float)
    w, b, mean, scale = V.fit_masked(x, y, [0, 2])
    assert w[1] == 0.0 and mean[1] == 0.0 and scale[1] == 1.0
    assert np.allclose(V.probability(x, (w, b, mean, scale)), V.probability(x[:, [0, 2]], V.fit(x[:, [0, 2]], y)))
    # Whatever the dropped column holds, missing included, the probability is the same.
    probe = x[:5].copy()
    probe[:, 1] = [1e3, -7.0, np.nan, 0.0, 42.0]
    assert np.allclose(V.probability(probe, (w, b, mean, scale)), V.probability(x[:5], (w, b, mean, scale)))


def test_the_kept_row_is_the_kept_candidates_features_and_the_verifiers_logit():
    cs = [candidate([0, 0, 0], overlap=0.1), candidate([1, 0, 0], overlap=0.4)]
    cs[1]["kept"] = True
    verifier = V.fit(V.features(cs), np.array([0.0, 1.0]))
    row = V.kept_row({"candidates": cs}, verifier)
    x = V.features(cs)
    p = V.probability(x[1:], verifier)[0]
    assert np.allclose(row[:-1], x[1], equal_nan=True) and math.isclose(row[-1], math.log(p / (1 - p)))
    assert V.kept_row({"candidates": [candidate([0, 0, 0])]}, verifier) is None
    assert V.kept_row({"error": "unreadable"}, verifier) is None
