"""Training throughput of the thesis network against this machine's limit.

The limit: FLOPs per training sample of the 10 x 128 ReLU network (forward pass
2*sum(n_in*n_out), training ~3x that for the backward pass) times the FLOP rate of a
large float32 matrix product measured in the same run (Keras' backend). Prints samples/s
at several batch sizes and the fraction of the limit reached.

With ``--accuracy``, also trains the thesis preset's Cm model (feature set long_fs2, the
``thesis`` campaign, flight_test sensors) twice, with the speed-ups the presets use
(batch 1024, ``steps_per_execution=8``) and without them (batch 256, one step per
execution), and prints both validation losses and wall times.

Run: ``python benchmarks/bench_training.py [--accuracy]``
"""

import os
import sys
import time
from pathlib import Path

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402


def main(n_samples=44000, n_inputs=15):
    import keras

    from sysid.identification.regressor import build_network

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
    fwd = 2 * sum(i * o for i, o in zip(sizes[:-1], sizes[1:]))
    per_sample = 3 * fwd
    limit = flops_rate / per_sample
    print(f"matmul 2048^2 float32: {flops_rate / 1e9:.1f} GFLOP/s ({keras.backend.backend()}); "
          f"network {per_sample / 1e6:.2f} MFLOP per training sample -> limit "
          f"{limit:,.0f} samples/s")
    rng = np.random.default_rng(1)
    x = rng.random((n_samples, n_inputs)).astype("float32")
    y = np.sin(x.sum(axis=1, keepdims=True)).astype("float32")
    for bs in (256, 1024, 4096):
        keras.utils.set_random_seed(0)
        m = build_network(n_inputs)
        m.compile(optimizer=keras.optimizers.Adam(1e-3), loss="mse", steps_per_execution=8)
        m.fit(x, y, batch_size=bs, epochs=1, verbose=0)
        t0 = time.perf_counter()
        m.fit(x, y, batch_size=bs, epochs=3, verbose=0)
        rate = 3 * n_samples / (time.perf_counter() - t0)
        print(f"batch {bs:5d}: {rate:9,.0f} samples/s = {100 * rate / limit:5.1f} % of the limit")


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
    main()
    if "--accuracy" in sys.argv[1:]:
        accuracy_check()
