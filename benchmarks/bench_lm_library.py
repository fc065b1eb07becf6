"""The project's Levenberg–Marquardt (:func:`sysid.weight_balance.lm.fit_lm`) against the
``tf-levenberg-marquardt`` library on the WNN of the weight-and-balance paper preset.

The library needs ``keras.config.set_floatx('float64')`` process-wide (it builds its
buffers in the model's dtype policy and fails on float64 layers under a float32 policy)
and stops after a fixed number of epochs; :func:`fit_lm` stops at the label-noise floor.
Both start from the same seeded weights; full batch.

Run: ``pip install tf-levenberg-marquardt && python benchmarks/bench_lm_library.py``
"""

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main():
    try:
        from tf_levenberg_marquardt.loss import MeanSquaredError
        from tf_levenberg_marquardt.model import ModelWrapper
    except ImportError:
        print("tf-levenberg-marquardt is not installed: pip install tf-levenberg-marquardt")
        return
    import keras
    import tensorflow as tf

    keras.config.set_floatx("float64")
    from sysid.weight_balance.data import training_spec, wb_trims
    from sysid.weight_balance.lm import fit_lm
    from sysid.weight_balance.models import W_SCALE, _inputs, build_wnn

    train = wb_trims(training_spec(), seed=0)
    x, q, th = _inputs(train)
    xw = np.concatenate([x, q, th], axis=1)
    y = train["weight_label_lbf"].to_numpy()[:, None] / W_SCALE
    truth = train["weight_lbf"].to_numpy()

    def score(m):
        w = np.asarray(m(xw), float)[:, 0] * W_SCALE
        return (np.sqrt(np.mean((w - y[:, 0] * W_SCALE) ** 2)),
                np.percentile(np.abs(w - truth), 99))

    keras.utils.set_random_seed(0)
    m, _ = build_wnn(x.mean(0), x.var(0))
    t0 = time.perf_counter()
    r = fit_lm(m, xw, y, max_iter=300, noise_floor=(200.0 / W_SCALE) ** 2)
    dt = time.perf_counter() - t0
    rm, p99 = score(m)
    print(f"sysid.weight_balance.lm.fit_lm: {r.iterations} iterations ({r.reason}) in {dt:.1f} s; RMSE vs "
          f"labels {rm:.1f} lbf, p99 vs truth {p99:.1f} lbf")
    for epochs in (r.iterations, 200):
        keras.utils.set_random_seed(0)
        m, _ = build_wnn(x.mean(0), x.var(0))
        mw = ModelWrapper(m)
        mw.compile(optimizer=keras.optimizers.SGD(1.0), loss=MeanSquaredError())
        ds = tf.data.Dataset.from_tensor_slices((xw, y)).batch(len(y))
        t0 = time.perf_counter()
        mw.fit(ds, epochs=epochs, verbose=0)
        dt2 = time.perf_counter() - t0
        rm, p99 = score(m)
        print(f"tf-levenberg-marquardt: {epochs} epochs in {dt2:.1f} s ({dt2 / dt:.1f}x); RMSE "
              f"vs labels {rm:.1f} lbf, p99 vs truth {p99:.1f} lbf")


if __name__ == "__main__":
    main()
