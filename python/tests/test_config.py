"""Config: the flat form (checkpoints, config.json, manifest.json) and the nested sections; the base
presets and the shipped models' recipes in experiments/<model>/config.json."""
import json
import os

import pytest

from imlove.config import EXPERIMENTS, PRESETS, Config, experiments, load_config

REPO = os.path.dirname(EXPERIMENTS)


def test_flat_and_nested_forms_round_trip():
    for cfg in PRESETS.values():
        assert Config.from_dict(cfg.to_dict()) == cfg
        assert Config.from_dict(cfg.to_nested()) == cfg
    flat = load_config("cpu-rgb").to_dict()
    assert flat["point_colors"] is True and flat["stage2_gt_frustum"] == 0.5 and flat["lr"] == 3e-4
    assert "model" not in flat and len(flat) == 1 + sum(len(v) for k, v in PRESETS["cpu"].to_nested().items()
                                                         if k != "name")


def test_json_config_files_flat_or_nested(tmp_path):
    for i, d in enumerate(({"base": "tiny", "point_colors": True, "lr": 0.01},
                           {"base": "tiny", "model": {"point_colors": True}, "optim": {"lr": 0.01}})):
        p = tmp_path / f"c{i}.json"
        p.write_text(json.dumps(d))
        cfg = load_config(str(p))
        assert cfg.name == "tiny" and cfg.model.point_colors and cfg.optim.lr == 0.01
        assert cfg.model.num_points == PRESETS["tiny"].model.num_points


def test_presets_are_not_shared():
    cfg = load_config("tiny")
    cfg.model.use_image = False
    assert PRESETS["tiny"].model.use_image
    assert PRESETS["tiny"].replace(use_image=False).model.use_image is False


# The flat form of the tiny preset as checkpoints, config.json and manifest.json held it before the
# sections: old files must keep loading, and new ones keep the same keys and values.
TINY_FLAT = {
    'name': 'tiny', 'num_points': 256, 'channels': 32, 'image_width': 64, 'image_height': 48, 'feature_stride': 8,
    'pyramid_bins': [1, 2, 3, 6], 'level_ratios': [4, 4, 4], 'knn': [8, 8, 8],
    'sa_mlps': [[16, 32], [32, 32], [32, 64]], 'interp_k': 3, 'point_input': 'ppf', 'normal_k': 8,
    'point_colors': False, 'attn_heads': 2, 'freeze_backbone_blocks': 5, 'use_image': True, 'overlap_evidence': True,
    'aligned_overlap': True, 'aligned_rot_deg': 3.0, 'aligned_trans_m': 0.05, 'aligned_bad_fraction': 0.25,
    'frustum_threshold': 0.5, 'overlap_threshold': 0.5, 'min_points_frustum': 32, 'min_points_overlap': 16,
    'temperature': 0.07, 'iterations': 3, 'alpha': 1.0, 'beta': 1.0, 'gamma': 1.0, 'corr_radius': 0.1,
    'train_iterations': 2, 'detach_pose_weights': False, 'pose_warmup': 0.3, 'train_max_stage1': 384,
    'stage2_gt_frustum': 0.0, 'lr': 0.001, 'backbone_lr': 0.0001, 'weight_decay': 0.0001, 'batch_size': 2,
    'epochs': 1000, 'seed': 0, 'aug_rotation_deg': 20.0, 'aug_rotation_prob': 0.5, 'aug_jitter_sigma': 0.005,
    'aug_jitter_clip': 0.02, 'aug_dropout': 0.2, 'aug_color': 0.2, 'aug_color_dropout': 0.3,
    'train_cached_draws': 0, 'train_sampling': 'random'}


def test_flat_form_is_unchanged():
    assert PRESETS["tiny"].to_dict() == TINY_FLAT
    assert Config.from_dict(TINY_FLAT) == PRESETS["tiny"]


def test_base_presets_only_in_config_py():
    assert sorted(PRESETS) == ["cpu", "paper", "tiny"]


def test_every_shipped_model_has_its_recipe_and_it_is_what_trained_it():
    """experiments/<model>/config.json, by folder, by name or by the name it sets (the name the runs'
    recorded commands use), resolves to the config in the shipped model's manifest.json."""
    shipped = sorted(n for n in os.listdir(os.path.join(REPO, "models"))
                     if os.path.exists(os.path.join(REPO, "models", n, "manifest.json")))
    assert shipped and experiments() == shipped
    for name in shipped:
        with open(os.path.join(REPO, "models", name, "manifest.json")) as f:
            trained = json.load(f)["config"]
        folder = os.path.join(EXPERIMENTS, name)
        cfg = load_config(folder)
        for spec in (name, folder + "/", os.path.join(folder, "config.json"), cfg.name):
            assert load_config(spec) == cfg, spec
        assert cfg.to_dict() == trained, name


def test_recipes_derive_from_each_other():
    rgb, i6, b = load_config("imlove-kitchen-rgb"), load_config("imlove-kitchen-i6"), load_config("imlove-kitchen-b")
    assert rgb.model.point_colors and rgb.loss.gamma == 0.25 and rgb.optim.lr == 3e-4
    assert i6.replace(name="cpu-rgb", lr=3e-4, backbone_lr=1e-4) == rgb
    assert b == i6.replace(name="cpu-rgb-i6-b", use_image=False)
    assert load_config("imlove-kitchen") == PRESETS["cpu"]


def test_a_json_config_may_start_from_an_experiment(tmp_path):
    p = tmp_path / "slow.json"
    p.write_text(json.dumps({"base": "imlove-kitchen-i6", "lr": 1e-5}))
    cfg = load_config(str(p))
    assert cfg.name == "cpu-rgb-i6" and cfg.optim.lr == 1e-5 and cfg.optim.backbone_lr == 3e-5


def test_unknown_and_looping_configs_are_errors(tmp_path):
    with pytest.raises(ValueError, match="not a preset"):
        load_config("cpu-rgb-i6b")  # the unshipped second fine-tune: a note on the imlove-kitchen-i6 card now
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps({"base": str(b)}))
    b.write_text(json.dumps({"base": str(a)}))
    with pytest.raises(ValueError, match="loop"):
        load_config(str(a))
