"""Training throughput of the thesis network, alone and stacked, against this machine's limit.

The limit: FLOPs per training sample of the 10 x 128 ReLU network (forward pass
2*sum(n_in*n_out), training ~3x that for the backward pass) times the FLOP rate of a
large float32 matrix product measured in the same run (Keras' backend).

Measured through the code the toolkit trains with (``fit_stacked``; a model trained
alone is a stack of one): samples/s of one network, and in aggregate of K towers trained
as one computation (K = 2; 6, the short-period stack of the thesis preset: CD, CL, Cm x
two feature sets; 18, that stack over three seeds), each the median epoch time after the
first epoch (which builds the graph), at batch 1024. Also one network at batch 256 and
4096, and the baseline: one Keras ``Sequential`` trained by a plain ``Model.fit``.

With ``--accuracy``, also trains the thesis preset's Cm model (feature set long_fs2, the
``thesis`` campaign, flight_test sensors) twice, with the speed-ups the presets use
(batch 1024, ``steps_per_execution=8``) and without them (batch 256, one step per
execution), and prints both validation losses and wall times.

Run: ``python benchmarks/bench_training.py [--json] [--accuracy]``; ``--json`` prints one
JSON line (``samples_per_s_single``, ``samples_per_s_stacked`` (K = 18, the largest
stack the thesis preset trains over three seeds; ``stacked_towers``),
``limit_samples_per_s``, ``fraction_of_limit_single``, ``fraction_of_limit_stacked`` and
the figures per K in ``by_towers``).
"""

import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402


def _limit(n_inputs):
    import keras

    a = keras.ops.convert_to_tensor(np.random.default_rng(0).standard_normal((2048, 2048)),
                                    dtype="float32")
    keras.ops.matmul(a, a)
    reps = 10
    t0 = time.perf_counter()
    for _ in range(reps):
        c = keras.ops.matmul(a, a)
    float(keras.ops.sum(c))
    flops_rate = reps * 2 * 2048 ** 3 / (time.perf_counter() - t0)
    sizes = [n_inputs] + [128] * 10 + [1]
    per_sample = 3 * 2 * sum(i * o for i, o in zip(sizes[:-1], sizes[1:]))
    return flops_rate, per_sample, flops_rate / per_sample


def _data(n_samples, n_inputs, n_manoeuvres=8):
    rng = np.random.default_rng(1)
    x = rng.random((n_samples, n_inputs))
    cols = {f"x{i}": x[:, i] for i in range(n_inputs)}
    cols["y"] = np.sin(x.sum(axis=1))
    cols["test_point"] = np.repeat([f"m{i}" for i in range(n_manoeuvres)],
                                   -(-n_samples // n_manoeuvres))[:n_samples]
    return pd.DataFrame(cols)


def _rate(k, data, fs, batch_size=1024, epochs=4):
    """Aggregate samples/s of ``k`` towers: median epoch time after the first."""
    from sysid.identification.regressor import CoefficientRegressor
    from sysid.identification.stacked import iter_stacked

    ests = [CoefficientRegressor(fs, "y", seed=s, epochs=epochs, batch_size=batch_size,
                                 validation_fraction=0.0) for s in range(k)]
    times, t0 = [], time.perf_counter()
    for _ in iter_stacked(ests, data):
        t1 = time.perf_counter()
        times.append(t1 - t0)
        t0 = t1
    return k * len(data) / float(np.median(times[1:]))


def _plain_keras_rate(data, n_inputs, batch_size=1024):
    """Baseline: one Sequential network trained by a single ``Model.fit`` of 3 epochs."""
    import keras

    from sysid.identification.regressor import build_network

    x = data[[f"x{i}" for i in range(n_inputs)]].to_numpy("float32")
    y = data[["y"]].to_numpy("float32")
    keras.utils.set_random_seed(0)
    m = build_network(n_inputs)
    m.compile(optimizer=keras.optimizers.Adam(1e-3), loss="mse", steps_per_execution=8)
    m.fit(x, y, batch_size=batch_size, epochs=1, verbose=0)
    t0 = time.perf_counter()
    m.fit(x, y, batch_size=batch_size, epochs=3, verbose=0)
    return 3 * len(x) / (time.perf_counter() - t0)


def main(n_samples=44000, n_inputs=15, as_json=False):
    from sysid.identification.features import custom

    flops_rate, per_sample, limit = _limit(n_inputs)
    data = _data(n_samples, n_inputs)
    fs = custom("bench", tuple(f"x{i}" for i in range(n_inputs)))
    import keras

    out = {"backend": keras.backend.backend(), "gflops": flops_rate / 1e9,
           "mflop_per_sample": per_sample / 1e6, "limit_samples_per_s": limit,
           "n_samples": n_samples, "by_towers": {}, "single_by_batch": {}}
    if not as_json:
        print(f"matmul 2048^2 float32: {flops_rate / 1e9:.1f} GFLOP/s ({out['backend']}); "
              f"network {per_sample / 1e6:.2f} MFLOP per training sample -> limit "
              f"{limit:,.0f} samples/s")
    plain = _plain_keras_rate(data, n_inputs)
    out["plain_keras_single"] = plain
    if not as_json:
        print(f"baseline, Keras Sequential.fit alone, batch 1024: {plain:9,.0f} samples/s = "
              f"{100 * plain / limit:5.1f} % of the limit")
    for bs in (256, 4096):
        r = _rate(1, data, fs, batch_size=bs)
        out["single_by_batch"][bs] = r
        if not as_json:
            print(f"one network, batch {bs:5d}: {r:9,.0f} samples/s = "
                  f"{100 * r / limit:5.1f} % of the limit")
    for k in (1, 2, 6, 18):
        r = _rate(k, data, fs)
        out["by_towers"][k] = r
        if not as_json:
            print(f"{k:2d} tower(s), batch 1024: {r:9,.0f} samples/s in aggregate = "
                  f"{100 * r / limit:5.1f} % of the limit ({r / out['by_towers'][1]:.2f}x "
                  "one network)")
    out["samples_per_s_single"] = out["by_towers"][1]
    out["stacked_towers"] = 18
    out["samples_per_s_stacked"] = out["by_towers"][18]
    out["fraction_of_limit_single"] = out["by_towers"][1] / limit
    out["fraction_of_limit_stacked"] = out["by_towers"][18] / limit
    if as_json:
        print(json.dumps(out))


def accuracy_check():
    from sysid.coefficients.preprocess import preprocess_logs
    from sysid.flighttest.campaign import thesis_campaign
    from sysid.flighttest.flight import fly_points
    from sysid.identification.datasets import coefficient_data
    from sysid.identification.features import LONGITUDINAL_FS2
    from sysid.identification.regressor import CoefficientRegressor

    camp = thesis_campaign()
    data = preprocess_logs(fly_points(camp.select("short_period"), camp, sensors="flight_test"))
    cm = coefficient_data(data, "Cm")
    for label, kw in (("with speed-ups (batch 1024, 8 steps/execution)",
                       {"batch_size": 1024, "steps_per_execution": 8}),
                      ("without (batch 256, 1 step/execution)",
                       {"batch_size": 256, "steps_per_execution": 1})):
        t0 = time.perf_counter()
        est = CoefficientRegressor(LONGITUDINAL_FS2, cm.target, epochs=200, patience=15,
                                   seed=0, **kw).fit(cm.train)
        dt = time.perf_counter() - t0
        m = est.evaluate(cm.validation)
        print(f"Cm long_fs2 {label}: validation loss {m['mse']:.4e}, MAE {m['mae']:.4e}, "
              f"{est.epochs_run_} epochs, {dt:.0f} s")


if __name__ == "__main__":
    main(as_json="--json" in sys.argv[1:])
    if "--accuracy" in sys.argv[1:]:
        accuracy_check()
