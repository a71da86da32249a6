"""Config: the flat form (checkpoints, config.json, manifest.json) and the nested sections."""
import json

from imlove.config import PRESETS, Config, load_config


def test_flat_and_nested_forms_round_trip():
    for cfg in PRESETS.values():
        assert Config.from_dict(cfg.to_dict()) == cfg
        assert Config.from_dict(cfg.to_nested()) == cfg
    flat = PRESETS["cpu-rgb"].to_dict()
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
