"""Overhead per training job of the Ray engine against the local engines.

The jobs: every distinct model of ``python -m sysid.compare all --preset quick`` as its own
job (14 jobs), each a small network (2 x 16, one epoch) so the engine's cost dominates.
Each engine trains them into a fresh cache folder:

- in this process, one after another (the work itself: the baseline);
- the local process pool with 2 workers (``--jobs 2``);
- Ray with 2 CPUs started here, counting its start, and again on the warm instance.

Prints wall time per job and the overhead per job against the in-process run divided by
the 2 workers' parallelism, and checks that every engine wrote the same models (their
weights, bit for bit).

Run: ``python benchmarks/bench_engine.py``
"""

import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402


def main():
    from sysid.compare.engine import LocalEngine, RayEngine
    from sysid.compare.specs import model_specs, unique_specs
    from sysid.compare.stages import modelling_data
    from sysid.flighttest.campaign import preset as campaign_preset
    from sysid.identification.regressor import CoefficientRegressor

    tmp = Path(tempfile.mkdtemp(prefix="bench_engine_"))
    camp = campaign_preset("reduced")
    md = modelling_data(camp, tmp / "cache", show=False)
    cfg = {"epochs": 1, "patience": 8, "batch_size": 1024, "seed": 0,
           "validation_fraction": 0.0, "hidden_layers": 2, "units": 16}
    specs = model_specs(camp, ("features", "envelope"), md.data_key, cfg)
    unique = unique_specs(specs)
    stacks = [[s] for s in unique]
    n = len(stacks)

    def label(k, st):
        return f"job {k}"

    def timed(engine, folder):
        t0 = time.perf_counter()
        engine.train(stacks, md.data_path, folder, cfg, label, False)
        return time.perf_counter() - t0

    runs = {}
    runs["in-process"] = timed(LocalEngine(1), tmp / "m_inproc")
    runs["local pool, 2 workers"] = timed(LocalEngine(2), tmp / "m_pool")
    ray = RayEngine(None, 2)
    t0 = time.perf_counter()
    ray._init()
    start = time.perf_counter() - t0
    cold = timed(ray, tmp / "m_ray")
    runs["Ray, 2 CPUs (with start)"] = start + cold
    runs["Ray, 2 CPUs (warm)"] = timed(ray, tmp / "m_ray_warm")
    ray.close()
    base = runs["in-process"]
    print(f"{n} jobs (2 x 16 network, 1 epoch each); Ray start {start:.1f} s")
    print(f"{'engine':28s} {'wall s':>7s} {'s/job':>6s} {'overhead s/job':>15s}")
    for name, wall in runs.items():
        ideal = base if name == "in-process" else base / 2
        print(f"{name:28s} {wall:7.1f} {wall / n:6.2f} {(wall - ideal) / n:15.2f}")
    ref = tmp / "m_inproc"
    for folder in ("m_pool", "m_ray", "m_ray_warm"):
        for s in unique:
            a = CoefficientRegressor.load(ref / s.key).model_.get_weights()
            b = CoefficientRegressor.load(tmp / folder / s.key).model_.get_weights()
            assert all(np.array_equal(x, y) for x, y in zip(a, b)), (folder, s.key)
    print("every engine wrote the same models (weights bit for bit)")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
