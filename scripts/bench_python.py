"""Time per pair through pyimlove against the CLI's in-process time (`imlove eval`'s s/pair) on the
same pairs: the demo example, K times over, as a `pairs` dataset. Each round runs both sides (the
order alternating) so that a busy machine slows both alike: eval (its records' `seconds`, reading
the pair included) and pyimlove (wall time of `Registrar.register` on the pair's paths, and on
arrays read beforehand), each side's number the mean seconds per pair of the round; printed: the
medians over the rounds, and the median of the rounds' ratios. Same threads (2).

    .venv/bin/python scripts/bench_python.py [--pairs K] [--rounds R] [--threads N]
"""

import argparse
import json
import os
import statistics
import subprocess
import tempfile
import time

import numpy as np
import pyimlove
from imlove.ply import read_ply
from PIL import Image

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
EXAMPLE = os.path.join(REPO, "examples", "synthetic-room")


def eval_round(binary, root, out, threads):
    subprocess.run([binary, "-q", "eval", "--dataset", "pairs", "--root", root, "--output", out, "--threads",
                    str(threads)], check=True, capture_output=True)
    with open(os.path.join(out, "pairs.jsonl")) as f:
        return statistics.mean(json.loads(line)["seconds"] for line in f)


def python_round(reg, pairs, inside):
    """Mean wall seconds of `register` per pair; appends the pipeline's own (`timings["total"]`) to `inside`."""
    times = []
    for p in pairs:
        t0 = time.perf_counter()
        r = reg.register(*p)
        times.append(time.perf_counter() - t0)
        inside.append(r.timings["total"])
    return statistics.mean(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--bin", default=os.environ.get("IMLOVE_BIN", os.path.join(REPO, "target", "release", "imlove")))
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = os.path.join(tmp, "pairs")
        os.makedirs(root)
        for i in range(a.pairs):
            os.symlink(EXAMPLE, os.path.join(root, f"room-{i}"))
        paths = [tuple(os.path.join(root, f"room-{i}", n) for n in ("P.ply", "Q.ply", "I.png")) for i in range(a.pairs)]
        arrays = [(read_ply(p), read_ply(q), np.asarray(Image.open(im).convert("RGB"))) for p, q, im in paths]
        reg = pyimlove.Registrar(threads=a.threads)
        cli, py_paths, py_arrays, inside = [], [], [], []
        for r in range(a.rounds):
            if r % 2:
                py_paths.append(python_round(reg, paths, inside))
                py_arrays.append(python_round(reg, arrays, []))
            cli.append(eval_round(a.bin, root, os.path.join(tmp, f"eval-{r}"), a.threads))
            if not r % 2:
                py_paths.append(python_round(reg, paths, inside))
                py_arrays.append(python_round(reg, arrays, []))
    c, pp, pa = (statistics.median(x) for x in (cli, py_paths, py_arrays))

    def ratio(xs):
        return statistics.median(x / y for x, y in zip(xs, cli))

    print(f"{a.pairs} pairs x {a.rounds} rounds, {a.threads} threads; seconds per pair (median of the rounds' means)")
    print(f"imlove eval (in-process)   {c:.3f}   rounds {' '.join(f'{x:.3f}' for x in cli)}")
    print(f"pyimlove, paths            {pp:.3f}   rounds {' '.join(f'{x:.3f}' for x in py_paths)}   "
          f"ratio {ratio(py_paths):.3f}")
    print(f"pyimlove, arrays           {pa:.3f}   rounds {' '.join(f'{x:.3f}' for x in py_arrays)}   "
          f"ratio {ratio(py_arrays):.3f}")
    print(f"register_pair alone (timings_s total, pyimlove's path calls): median {statistics.median(inside):.3f} "
          "(eval's seconds also hold its ground-truth overlap and error computations)")


if __name__ == "__main__":
    main()
