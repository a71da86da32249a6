"""Benchmark (not a test): seconds per pair of `imlove eval` on one split, the current binary (at
its defaults and at any other settings) against a baseline binary, in the same run. The runs go
in rotating order for several rounds, since the machine's speed drifts over minutes; each run's
median, and per setting the median of its rounds and its ratio to the baseline's.

    .venv/bin/python scripts/split_time.py SPLIT BASELINE [--rounds R] [--variant NAME=FLAGS]...

SPLIT is a folder under data/ (scripts/make_splits.sh, make_domains.sh). BASELINE is a binary or
a commit, built once into target/baseline/imlove-COMMIT. Each run is `imlove -q eval --dataset
triplets --root data/SPLIT --jobs 2 --threads 1` and its records stay in --out. The last table
also compares pair by pair: the median of each pair's seconds (its median over the rounds) against
the baseline's, over the pairs the setting computes the photo pose of and over the others.
"""

from __future__ import annotations

import argparse
import shlex
import statistics
import subprocess
import tempfile
from pathlib import Path

from imlove.draws import load, photo_computed, right

ROOT = Path(__file__).resolve().parents[1]
CURRENT = ROOT / "target" / "release" / "imlove"
#: Every run's eval flags but the split and the output.
EVAL = ["--dataset", "triplets", "--jobs", "2", "--threads", "1"]


def baseline_binary(spec: str) -> Path:
    """The baseline: `spec` itself where it is a file, else the commit `spec` built once."""
    if Path(spec).is_file():
        return Path(spec).resolve()
    rev = ["git", "rev-parse", "--short", spec]
    commit = subprocess.run(rev, cwd=ROOT, check=True, capture_output=True, text=True).stdout.strip()
    out = ROOT / "target" / "baseline" / f"imlove-{commit}"
    if out.is_file():
        return out
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "tree"
        subprocess.run(
            ["git", "worktree", "add", "--detach", str(tree), commit], cwd=ROOT, check=True, capture_output=True
        )
        try:
            target = ROOT / "target" / "baseline" / "build"
            build = ["cargo", "build", "--release", "--locked", "--bin", "imlove", "--target-dir", str(target)]
            subprocess.run(build, cwd=tree, check=True)
            out.parent.mkdir(parents=True, exist_ok=True)
            (target / "release" / "imlove").replace(out)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT, check=True)
    return out


def summary(records: list[dict]) -> dict:
    seconds = [r["seconds"] for r in records]
    photo = [r["seconds"] for r in records if photo_computed(r)]
    return {
        "median": statistics.median(seconds),
        "mean": statistics.mean(seconds),
        "photo_median": statistics.median(photo) if photo else None,
        "registered": sum(map(right, records)),
        "photo": sum(map(photo_computed, records)),
        "redraw": sum(1 for r in records if r.get("redraw")),
        "first_pass": sum(1 for r in records if r.get("first_pass_stopped")),
        "pairs": len(records),
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("split")
    ap.add_argument("baseline", help="a binary, or a commit to build")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument(
        "--variant", action="append", default=[], metavar="NAME=FLAGS", help="the current binary, with FLAGS"
    )
    ap.add_argument("--out", type=Path, help="where the runs' records go (default: a temporary folder)")
    a = ap.parse_args(argv)
    root = ROOT / "data" / a.split
    if not (root / "manifest.json").is_file():
        raise SystemExit(f"error: {root}: no triplet split (scripts/make_splits.sh, scripts/make_domains.sh)")
    runs = {"baseline": [str(baseline_binary(a.baseline))], "default": [str(CURRENT)]}
    for v in a.variant:
        name, _, flags = v.partition("=")
        runs[name] = [str(CURRENT), *shlex.split(flags)]
    names = list(runs)
    with tempfile.TemporaryDirectory() as tmp:
        out = a.out or Path(tmp)
        table: dict[str, list[dict]] = {n: [] for n in names}
        records: dict[str, list[dict]] = {n: [] for n in names}
        print(
            "| run | round | median s/pair | mean s/pair | registered | photo pose computed | its pairs' median s | drawn again "
            "| stopped after the first pass |"
        )
        print("|---|---|---|---|---|---|---|---|---|")
        for k in range(a.rounds):
            # Rotate the order each round so that no setting always runs first.
            for name in names[k % len(names) :] + names[: k % len(names)]:
                folder = out / f"{name}-{k}"
                binary, *flags = runs[name]
                cmd = [binary, "-q", "eval", *EVAL, "--root", str(root), *flags, "--output", str(folder)]
                done = subprocess.run(cmd, check=False, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
                if done.returncode != 0:
                    last = (done.stderr.strip().splitlines() or ["no message"])[-1]
                    raise SystemExit(f"error: the {name} run failed (exit {done.returncode}): {last}")
                records[name].append(load(folder))
                s = summary(list(records[name][-1].values()))
                table[name].append(s)
                photo = "-" if s["photo_median"] is None else f"{s['photo_median']:.3f}"
                cells = (
                    f"{s['median']:.3f} | {s['mean']:.3f} | {s['registered']} / {s['pairs']} | {s['photo']} | {photo} "
                    f"| {s['redraw']} | {s['first_pass']}"
                )
                print(f"| {name} | {k} | {cells} |", flush=True)
    base = statistics.median(s["median"] for s in table["baseline"])
    base_mean = statistics.median(s["mean"] for s in table["baseline"])
    print(
        "\n| run | median of the rounds' medians (s/pair) | ratio to the baseline | median of their means | ratio "
        "| pair by pair, without the photo pose | with it |"
    )
    print("|---|---|---|---|---|---|---|")
    for name in names:
        m = statistics.median(s["median"] for s in table[name])
        mean = statistics.median(s["mean"] for s in table[name])
        without, with_photo = pair_ratios(records[name], records["baseline"])
        print(f"| {name} | {m:.3f} | {m / base:.2f} | {mean:.3f} | {mean / base_mean:.2f} | {without} | {with_photo} |")


def pair_ratios(runs: list[dict], baseline: list[dict]) -> tuple[str, str]:
    """The median over pairs of each pair's median seconds (over the rounds) against the
    baseline's: of the pairs whose photo pose this setting did not compute (in its first round),
    and of those whose it did ("-" where none)."""

    def seconds(rounds: list[dict], name: str) -> float:
        return statistics.median(r[name]["seconds"] for r in rounds)

    groups: tuple[list[float], list[float]] = ([], [])
    for name, rec in runs[0].items():
        groups[bool(photo_computed(rec))].append(seconds(runs, name) / seconds(baseline, name))
    return tuple(f"{statistics.median(g):.2f} ({len(g)})" if g else "-" for g in groups)  # type: ignore[return-value]


if __name__ == "__main__":
    main()
