"""The image ablation of `python -m imlove.evaluate --image other-pair`."""
from imlove.evaluate import with_other_images


def test_other_pair_images_come_from_half_the_list_away_and_labels_stay():
    samples = [{"name": f"t{i}", "image": f"img{i}", "P_frustum": [i]} for i in range(5)]
    swapped = with_other_images(samples)
    assert [s["image"] for s in swapped] == ["img2", "img3", "img4", "img0", "img1"]
    assert [s["P_frustum"] for s in swapped] == [[i] for i in range(5)]
    assert all(s["image"] != o["image"] for s, o in zip(swapped, samples))
    assert samples[0]["image"] == "img0", "the input samples are not changed"
