"""Structured (physics-embedding) networks for weight and balance (Idan et al., 2004).

WNN: inputs (Mach, alpha, elevator, gamma) -> 7 tanh -> 7 tanh -> linear = an implicit
Cz; a fixed, non-trainable output layer turns it into the weight,
``W = -qbar S Cz / cos(theta)`` (:func:`sysid.weight_balance.weight_from_cz`).
XNN: the same trainable layout -> an implicit Cm_ref; the fixed layer
``xcg = xcg_ref + Cm_ref / Cz`` uses the frozen WNN's Cz. Trained in sequence (the
paper's Fig. 3). Inputs are standardised by a non-trainable Normalization layer fitted
on the training set; the weight is produced in units of :data:`W_SCALE` lbf so that
Adam sees numbers of order one. Layers are float64 so that Levenberg–Marquardt
(:mod:`sysid.lm`) converges to the noise floor rather than to float32 round-off.
"""

import numpy as np

from .errors import SysidError

__all__ = ["INPUTS", "W_SCALE", "build_wnn", "build_xnn", "fit_wb", "WBModels",
           "WBModelError"]

#: Network inputs (columns of :func:`sysid.wb_data.wb_trims`), in order.
INPUTS = ("mach", "alpha_deg", "elevator_deg", "gamma_deg")
W_SCALE = 24000.0
S_FT2 = 300.0
XCG_REF = 0.35


class WBModelError(SysidError, ValueError):
    """The weight-and-balance networks cannot be built or trained as asked."""


def _inputs(df):
    cols = dict(df)
    if "gamma_deg" not in df.columns:
        cols["gamma_deg"] = np.degrees(df["gamma_rad"].to_numpy())
    missing = [c for c in INPUTS + ("qbar_psf", "theta_rad") if c not in cols]
    if missing:
        raise WBModelError(f"the data lacks the column(s) {missing}.")
    x = np.stack([np.asarray(cols[c], float) for c in INPUTS], axis=-1)
    return x, np.asarray(cols["qbar_psf"], float)[:, None], \
        np.asarray(cols["theta_rad"], float)[:, None]


def _trunk(keras, x_in, mean, var, hidden, name):
    norm = keras.layers.Normalization(mean=mean, variance=var, dtype="float64",
                                      name=f"{name}_norm")
    h = norm(x_in)
    for i in range(2):
        h = keras.layers.Dense(hidden, activation="tanh", dtype="float64",
                               name=f"{name}_h{i + 1}")(h)
    return keras.layers.Dense(1, dtype="float64", name=name)(h)


def build_wnn(mean, var, hidden=7):
    """WNN as a Keras model ``[Mach, alpha, elevator, gamma, qbar, theta] (n,6) -> W/W_SCALE``.

    Only the first four columns feed the trainable part; qbar and theta feed the fixed
    layer. Returns ``(model, cz_model)``; ``cz_model`` maps the four inputs to the
    implicit Cz.
    """
    import keras

    xin = keras.Input((len(INPUTS) + 2,), dtype="float64", name="x_qbar_theta")
    x = keras.layers.Lambda(lambda a: a[:, :4], dtype="float64", name="x")(xin)
    q = keras.layers.Lambda(lambda a: a[:, 4:5], dtype="float64", name="qbar_psf")(xin)
    th = keras.layers.Lambda(lambda a: a[:, 5:6], dtype="float64", name="theta_rad")(xin)
    x4 = keras.Input((len(INPUTS),), dtype="float64", name="x4")
    cz_model = keras.Model(x4, _trunk(keras, x4, mean, var, hidden, "cz"), name="wnn_cz")
    cz = cz_model(x)
    w = keras.layers.Lambda(
        lambda a: -a[1] * S_FT2 * a[0] / (keras.ops.cos(a[2]) * W_SCALE),
        dtype="float64", name="weight_fixed")([cz, q, th])
    return keras.Model(xin, w, name="wnn"), cz_model


def build_xnn(cz_model, mean, var, hidden=7):
    """XNN ``x -> xcg`` with the frozen WNN's Cz in the fixed layer.

    Returns ``(model, cm_model)``; ``cm_model`` maps ``x`` to the implicit Cm_ref.
    """
    import keras

    cz_model.trainable = False
    x = keras.Input((len(INPUTS),), dtype="float64", name="x")
    cm = _trunk(keras, x, mean, var, hidden, "cm_ref")
    xcg = keras.layers.Lambda(lambda a: XCG_REF + a[0] / a[1], dtype="float64",
                              name="xcg_fixed")([cm, cz_model(x)])
    return keras.Model(x, xcg, name="xnn"), keras.Model(x, cm, name="xnn_cm")


class WBModels:
    """The trained pair: :meth:`predict` gives weight (lbf) and c.g. (fraction of cbar)."""

    def __init__(self, wnn, cz_model, xnn, cm_model, results):
        self.wnn, self.cz_model, self.xnn, self.cm_model = wnn, cz_model, xnn, cm_model
        self.results = results

    def predict(self, df):
        x, q, th = _inputs(df)
        w = np.asarray(self.wnn(np.concatenate([x, q, th], axis=1), training=False),
                       float)[:, 0] * W_SCALE
        xcg = np.asarray(self.xnn(x, training=False), float)[:, 0]
        return w, xcg

    def implicit(self, df):
        """The implicit coefficients (Cz, Cm_ref) the networks learnt."""
        x, _, _ = _inputs(df)
        return (np.asarray(self.cz_model(x, training=False), float)[:, 0],
                np.asarray(self.cm_model(x, training=False), float)[:, 0])


def fit_wb(train, method="lm", seed=0, max_iter=300, epochs=2000, hidden=7,
           noise_weight_lbf=200.0, noise_xcg=0.015):
    """Train WNN, then XNN with the WNN frozen, on noisy labels of a training set.

    ``method='lm'``: Levenberg–Marquardt stopping at the label-noise floor (or after
    ``max_iter`` iterations); ``method='adam'``: Keras' Adam for ``epochs`` epochs.
    """
    import keras

    from .lm import fit_lm

    if method not in ("lm", "adam"):
        raise WBModelError(f"method must be 'lm' or 'adam', got {method!r}.")
    x, q, th = _inputs(train)
    xw = np.concatenate([x, q, th], axis=1)
    yw = train["weight_label_lbf"].to_numpy(float)[:, None] / W_SCALE
    yx = train["xcg_label"].to_numpy(float)[:, None]
    mean, var = x.mean(axis=0), x.var(axis=0)
    keras.utils.set_random_seed(int(seed))
    wnn, cz_model = build_wnn(mean, var, hidden)
    results = {}
    if method == "lm":
        r = fit_lm(wnn, xw, yw, max_iter=max_iter,
                   noise_floor=(noise_weight_lbf / W_SCALE) ** 2)
        results["wnn"] = {"iterations": r.iterations, "reason": r.reason,
                          "rmse_lbf": float(np.sqrt(2 * r.cost / len(yw)) * W_SCALE)}
    else:
        wnn.compile(optimizer=keras.optimizers.Adam(1e-2), loss="mse")
        h = wnn.fit(xw, yw, epochs=epochs, batch_size=len(yw), verbose=0)
        results["wnn"] = {"epochs": epochs,
                          "rmse_lbf": float(np.sqrt(h.history["loss"][-1]) * W_SCALE)}
    xnn, cm_model = build_xnn(cz_model, mean, var, hidden)
    if method == "lm":
        r = fit_lm(xnn, x, yx, max_iter=max_iter, noise_floor=noise_xcg ** 2)
        results["xnn"] = {"iterations": r.iterations, "reason": r.reason,
                          "rmse_cbar": float(np.sqrt(2 * r.cost / len(yx)))}
    else:
        xnn.compile(optimizer=keras.optimizers.Adam(1e-2), loss="mse")
        h = xnn.fit(x, yx, epochs=epochs, batch_size=len(yx), verbose=0)
        results["xnn"] = {"epochs": epochs, "rmse_cbar": float(np.sqrt(h.history["loss"][-1]))}
    return WBModels(wnn, cz_model, xnn, cm_model, results)

