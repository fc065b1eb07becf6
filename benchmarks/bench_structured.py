"""Training throughput of a structured network against the thesis' plain network.

Both train through the code the toolkit uses (``fit_stacked``) on the same synthetic
rows (a pitching-moment-like target of alpha, elevator and qhat), batch 1024: the
thesis' 10 x 128 ReLU network on three inputs, and the structured network (3 x 64 tanh
of alpha and beta, terms elevator and qhat), each alone and as a stack of three (the
folds of a grouped CV). Each figure is the median epoch time after the first epoch
(which builds the graph); the ratio is measured in the same run.

Run: ``python benchmarks/bench_structured.py [--rows N] [--epochs E]``.
"""

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402


def _data(n, seed=0):
    rng = np.random.default_rng(seed)
    a = rng.uniform(-0.05, 0.35, n)
    d = pd.DataFrame({"alpha_rad": a, "beta_rad": rng.normal(0, 0.02, n),
                      "elevator_deg": rng.uniform(-8, 8, n),
                      "qhat": rng.normal(0, 0.01, n),
                      "test_point": [f"m{k}" for k in np.arange(n) % 20]})
    d["y"] = (0.02 - 0.5 * a + 2 * a ** 2 + (-0.01 - 0.02 * a) * d["elevator_deg"]
              + (-5 + 10 * a) * d["qhat"])
    return d


def _epoch_rate(make, data, towers, epochs):
    from sysid.identification.stacked import iter_stacked

    ests = [make(seed) for seed in range(towers)]
    stamps = [time.perf_counter()]
    for _ in iter_stacked(ests, data):
        stamps.append(time.perf_counter())
        if len(stamps) > epochs:
            break
    per_epoch = float(np.median(np.diff(stamps)[1:]))
    return towers * len(data) / per_epoch, per_epoch


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=100_000)
    ap.add_argument("--epochs", type=int, default=4)
    args = ap.parse_args(argv)

    from sysid.identification.features import custom
    from sysid.identification.regressor import CoefficientRegressor
    from sysid.identification.structured import STRUCTURED_NETWORK, StructuredRegressor

    data = _data(args.rows)
    common = dict(batch_size=1024, epochs=args.epochs + 1, validation_fraction=0.0,
                  patience=args.epochs + 2)

    def plain(seed):
        return CoefficientRegressor(custom("p", ("alpha", "elevator", "qhat")), "y",
                                    seed=seed, **common)

    def structured(seed):
        return StructuredRegressor(custom("t", ("elevator", "qhat")), "y", seed=seed,
                                   **STRUCTURED_NETWORK, **common)

    rows = {}
    for towers in (1, 3):
        for name, make in (("plain 10 x 128 ReLU", plain),
                           ("structured 3 x 64 tanh", structured)):
            rows[(name, towers)] = _epoch_rate(make, data, towers, args.epochs)
    print(f"{args.rows:,} rows, batch 1024, median of {args.epochs - 1} epochs after the "
          "first")
    for towers in (1, 3):
        base = rows[("plain 10 x 128 ReLU", towers)][0]
        for name in ("plain 10 x 128 ReLU", "structured 3 x 64 tanh"):
            rate, sec = rows[(name, towers)]
            print(f"{name:24s} x{towers}: {rate:10,.0f} samples/s ({sec:6.2f} s/epoch), "
                  f"{rate / base:5.2f}x the plain network")


if __name__ == "__main__":
    main()
