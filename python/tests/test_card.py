"""Model cards (imlove.card): each shipped model's card is what its recipe folder experiments/<model>/ and
its manifest.json make; a ship writes the measured results from a run's files into the recipe folder, and
a card made again without the run carries them as they are."""
import datetime
import json
import os
import re
import shutil

from imlove import card
from imlove.config import EXPERIMENTS, PRESETS, experiments

REPO = os.path.dirname(EXPERIMENTS)


def test_every_card_is_made_from_its_recipe_folder():
    """models/<model>/README.md is `python -m imlove.card <model>`'s output, byte for byte."""
    names = experiments()
    assert names
    for name in names:
        model = os.path.join(REPO, "models", name)
        with open(os.path.join(model, "README.md")) as f:
            assert card.card(name, os.path.join(EXPERIMENTS, name), model) == f.read(), name


def test_cards_and_recipes_name_no_machine_paths_or_tracker_issues():
    bad = re.compile(r"/work|/root|issue [0-9]|session")
    files = [os.path.join(REPO, "models", n, "README.md") for n in experiments()]
    files += [os.path.join(d, f) for d, _, fs in os.walk(EXPERIMENTS) for f in fs]
    for path in files:
        with open(path) as f:
            for i, line in enumerate(f, 1):
                assert not bad.search(line), f"{path}:{i}: {line.strip()}"


def test_portable_commands():
    cmd = "python -m imlove.train --init /work/runs/kitchen-b/selected.pt --out /home/x/runs/b-i6 --data data/t"
    assert card._portable(cmd) == ("python -m imlove.train --init runs/kitchen-b/selected.pt --out runs/b-i6 "
                                   "--data data/t")


def _write(path, obj):
    with open(path, "w") as f:
        json.dump(obj, f)
    return str(path)


def test_a_ship_writes_the_measured_results_and_a_card_made_again_carries_them(tmp_path):
    exp_root, models_root, run = tmp_path / "experiments", tmp_path / "models", tmp_path / "runs" / "demo"
    for d in (exp_root / "demo", models_root / "demo", run):
        d.mkdir(parents=True)
    (exp_root / "demo" / "config.json").write_text('{"base": "tiny"}\n')
    (exp_root / "demo" / "notes.md").write_text("## Notes\n\n- a note\n")
    with open(os.path.join(REPO, "models", "imlove-kitchen-b", "manifest.json")) as f:
        man = json.load(f)
    man["model"], man["config"] = "demo", PRESETS["tiny"].to_dict()
    man["training"]["command"] = "python -m imlove.train --config tiny --out /abs/dev/runs/demo"
    _write(models_root / "demo" / "manifest.json", man)

    val = {"n": 4, "registration_recall": 0.5, "mie_rot_deg": 9.0, "frustum_precision": 0.7}
    ident = {"n": 4, "registration_recall": 0.0, "mie_rot_deg": 20.0, "frustum_precision": 0.6}
    metrics = _write(run / "metrics.json", {
        "command": "x", "identity": ident, "epochs": 3, "val_triplets": 4, "train_data": ["data/none"],
        "val_data": ["data/none"], "history": [{"epoch": e, "val": dict(val, registration_recall=0.25 * e)}
                                               for e in (1, 2, 3)], "last": val, "best": val})
    _write(run / "selection.json", {"epoch": 2, "candidates": [{"epoch": e, "rr": 0.25 * e} for e in (1, 2, 3)]})
    summary = {"pairs": 4, "failures": 0, "registration_recall": 0.75, "mie_rot_deg": 3.25, "seconds_per_pair": 0.5}
    cli = _write(run / "cli.json", {"summary": summary})
    cli_ident = _write(run / "ident.json", {"summary": dict(summary, registration_recall=0.0, mie_rot_deg=20.0)})
    test = _write(run / "test.json", {"backend": "torch", "data": ["data/t"], "n": 4, "metrics": val,
                                      "identity": ident})
    dirs = ["demo", "--experiments", str(exp_root), "--models", str(models_root)]
    card.main(dirs + ["--metrics", metrics, "--cli-eval", f"low-val={cli}", "--cli-identity", f"low-val={cli_ident}",
                      "--test", test, "--checkpoint-kind", "selected", "--command", "bash scripts/ship.sh demo RUN"])
    results = (exp_root / "demo" / "results.md").read_text()
    assert results.startswith("## Measured results\n")
    assert datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d") in results
    assert "`bash scripts/ship.sh demo RUN`" in results and "core machine" in results
    assert "epoch 2 of 3" in results and "epoch 1: 25.0%, epoch 2: 50.0%, epoch 3: 75.0%" in results
    assert "| 75.0% | 0.0% |" in results and "| 3.25 | 20.00 |" in results  # the CLI's recall and MIE(R)
    text = (models_root / "demo" / "README.md").read_text()
    assert results.rstrip() in text and "- a note" in text
    assert "--out runs/demo" in text and "/abs/" not in text
    assert "`experiments/demo/`" in text and "`ship.env`" in text
    # the run folder goes; the card made again from the recipe folder alone is the same card
    shutil.rmtree(tmp_path / "runs")
    os.remove(models_root / "demo" / "README.md")
    card.main(dirs)
    assert (models_root / "demo" / "README.md").read_text() == text
