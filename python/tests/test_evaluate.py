"""The image ablation of `python -m imlove.evaluate --image other-pair`."""
from imlove.evaluate import with_other_images


def test_other_pair_images_come_from_half_the_list_away_and_labels_stay():
    samples = [{"name": f"t{i}", "image": f"img{i}", "P_frustum": [i]} for i in range(5)]
    swapped = with_other_images(samples)
    assert [s["image"] for s in swapped] == ["img2", "img3", "img4", "img0", "img1"]
    assert [s["P_frustum"] for s in swapped] == [[i] for i in range(5)]
    assert all(s["image"] != o["image"] for s, o in zip(swapped, samples))
    assert samples[0]["image"] == "img0", "the input samples are not changed"


def test_head_metrics_against_hand_checked_values():
    from imlove.validation import average_precision, precision_at_recall

    # ranked: hit, miss, hit, hit, miss -> precision at each rank 1, 1/2, 2/3, 3/4, 3/5 and recall
    # 1/3, 1/3, 2/3, 1, 1 (3 positives)
    scores, labels = [0.9, 0.8, 0.7, 0.6, 0.5], [1, 0, 1, 1, 0]
    assert abs(average_precision(scores, labels) - (1 + 2 / 3 + 3 / 4) / 3) < 1e-12
    assert abs(precision_at_recall(scores, labels, 0.5) - 3 / 4) < 1e-12
    assert precision_at_recall(scores, labels, 0.3) == 1.0
    # labels reversed: miss, hit, hit, miss, hit -> at recall >= 1/2: 2/3, 2/4, 3/5
    assert abs(precision_at_recall(scores, labels[::-1], 0.5) - 2 / 3) < 1e-12
    assert precision_at_recall(scores, [0] * 5, 0.5) != precision_at_recall(scores, [0] * 5, 0.5)  # nan
