"""Structured (physics-embedding) networks for weight and balance (Idan et al., 2004).

WNN: inputs (Mach, alpha, elevator, gamma) -> 7 tanh -> 7 tanh -> linear = an implicit
Cz; a fixed, non-trainable output layer turns it into the weight,
``W = -qbar S Cz / cos(theta)`` (:func:`sysid.weight_balance.weight_from_cz`).
XNN: the same trainable layout -> an implicit Cm_ref; the fixed layer
``xcg = xcg_ref + Cm_ref / Cz`` uses the frozen WNN's Cz. Trained in sequence (the
paper's Fig. 3). Inputs are standardised by a non-trainable Normalization layer fitted
on the training set; the weight is produced in units of :data:`W_SCALE` lbf so that
Adam sees numbers of order one. Layers are float64 so that Levenberg–Marquardt
(:mod:`sysid.weight_balance.lm`) converges to the noise floor rather than to float32 round-off.
"""

import numpy as np

from f16_model import AircraftParams

from ..backend import load_keras
from ..errors import SysidError

__all__ = ["INPUTS", "W_SCALE", "build_wnn", "build_xnn", "build_wxnn", "fit_wb",
           "fit_wxnn", "WBModels", "WXNNModel", "WBModelError", "save_wb_models",
           "load_wb_models"]

#: Network inputs (columns of :func:`sysid.weight_balance.data.wb_trims`), in order.
INPUTS = ("mach", "alpha_deg", "elevator_deg", "gamma_deg")
W_SCALE = 24000.0
#: Reference area (ft^2) and reference point (cbar) of the fixed layers: the plant's.
S_FT2 = float(AircraftParams().s_ft2)
XCG_REF = float(AircraftParams().xcg_ref)


class WBModelError(SysidError, ValueError):
    """The weight-and-balance networks cannot be built or trained as asked."""


def _inputs(df):
    cols = dict(df)
    if "gamma_deg" not in df.columns:
        cols["gamma_deg"] = np.degrees(df["gamma_rad"].to_numpy())
    missing = [c for c in INPUTS + ("qbar_psf", "theta_rad") if c not in cols]
    if missing:
        raise WBModelError(f"the data lacks the column(s) {missing}.")
    for c in INPUTS + ("qbar_psf", "theta_rad"):
        _check_finite(f"column {c!r}", cols[c])
    x = np.stack([np.asarray(cols[c], float) for c in INPUTS], axis=-1)
    return x, np.asarray(cols["qbar_psf"], float)[:, None], \
        np.asarray(cols["theta_rad"], float)[:, None]


def _check_finite(what, values):
    bad = ~np.isfinite(np.asarray(values, float))
    if bad.any():
        raise WBModelError(f"{what} has {int(bad.sum())} NaN/inf value(s), the first at row "
                           f"{int(np.flatnonzero(bad)[0])}; nothing was dropped.")


def _check_labels(train):
    for c in ("weight_label_lbf", "xcg_label"):
        if c not in train.columns:
            raise WBModelError(f"the training data lacks the label column {c!r}.")
        _check_finite(f"label column {c!r}", train[c])


def _envelope(train):
    from .data import WBEnvelope

    if {"alt_ft", "mach", "alpha_rad", "gamma_rad"} <= set(train.columns):
        return WBEnvelope.from_trims(train)
    return None


def _trunk(keras, x_in, mean, var, hidden, name, outputs=1):
    norm = keras.layers.Normalization(mean=mean, variance=var, dtype="float64",
                                      name=f"{name}_norm")
    h = norm(x_in)
    for i in range(2):
        h = keras.layers.Dense(hidden, activation="tanh", dtype="float64",
                               name=f"{name}_h{i + 1}")(h)
    return keras.layers.Dense(outputs, dtype="float64", name=name)(h)


def _split_inputs(keras):
    """The (n, 6) model input ``[x (4), qbar, theta]``, its three parts, and the (n, 4)
    input of a trainable trunk."""
    xin = keras.Input((len(INPUTS) + 2,), dtype="float64", name="x_qbar_theta")
    x = keras.layers.Lambda(lambda a: a[:, :4], dtype="float64", name="x")(xin)
    q = keras.layers.Lambda(lambda a: a[:, 4:5], dtype="float64", name="qbar_psf")(xin)
    th = keras.layers.Lambda(lambda a: a[:, 5:6], dtype="float64", name="theta_rad")(xin)
    return xin, x, q, th, keras.Input((len(INPUTS),), dtype="float64", name="x4")


def _weight_fixed(cz, qbar, theta):
    """Fixed layer, eq. (13) on Keras tensors: ``W / W_SCALE = -qbar S Cz / cos(theta)``."""
    keras = load_keras()

    return -qbar * S_FT2 * cz / (keras.ops.cos(theta) * W_SCALE)


def _xcg_fixed(cm, cz):
    """Fixed layer, eq. (14): ``xcg = xcg_ref + Cm_ref / Cz``."""
    return XCG_REF + cm / cz


def build_wnn(mean, var, hidden=7):
    """WNN as a Keras model ``[Mach, alpha, elevator, gamma, qbar, theta] (n,6) -> W/W_SCALE``.

    Only the first four columns feed the trainable part; qbar and theta feed the fixed
    layer. Returns ``(model, cz_model)``; ``cz_model`` maps the four inputs to the
    implicit Cz.
    """
    keras = load_keras()

    xin, x, q, th, x4 = _split_inputs(keras)
    cz_model = keras.Model(x4, _trunk(keras, x4, mean, var, hidden, "cz"), name="wnn_cz")
    cz = cz_model(x)
    w = keras.layers.Lambda(lambda a: _weight_fixed(*a), dtype="float64",
                            name="weight_fixed")([cz, q, th])
    return keras.Model(xin, w, name="wnn"), cz_model


def build_xnn(cz_model, mean, var, hidden=7):
    """XNN ``x -> xcg`` with the frozen WNN's Cz in the fixed layer.

    Returns ``(model, cm_model)``; ``cm_model`` maps ``x`` to the implicit Cm_ref.
    """
    keras = load_keras()

    cz_model.trainable = False
    x = keras.Input((len(INPUTS),), dtype="float64", name="x")
    cm = _trunk(keras, x, mean, var, hidden, "cm_ref")
    xcg = keras.layers.Lambda(lambda a: _xcg_fixed(*a), dtype="float64",
                              name="xcg_fixed")([cm, cz_model(x)])
    return keras.Model(x, xcg, name="xnn"), keras.Model(x, cm, name="xnn_cm")


class WBModels:
    """The trained pair: :meth:`predict` gives weight (lbf) and c.g. (fraction of cbar)."""

    def __init__(self, wnn, cz_model, xnn, cm_model, results, envelope=None, norm=None):
        self.wnn, self.cz_model, self.xnn, self.cm_model = wnn, cz_model, xnn, cm_model
        self.results = results
        #: (mean, variance, hidden) the networks were built with (for saving).
        self.norm = norm
        #: :class:`sysid.weight_balance.data.WBEnvelope` of the training set (None if unknown).
        self.envelope = envelope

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
    keras = load_keras()

    from .lm import fit_lm

    if method not in ("lm", "adam"):
        raise WBModelError(f"method must be 'lm' or 'adam', got {method!r}.")
    x, q, th = _inputs(train)
    _check_labels(train)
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
    return WBModels(wnn, cz_model, xnn, cm_model, results, _envelope(train),
                    (mean, var, hidden))


def build_wxnn(mean, var, hidden=7):
    """One-part WXNN (the paper's Fig. 2): one trunk, two outputs, both fixed layers.

    ``[Mach, alpha, elevator, gamma, qbar, theta] (n,6) -> [W/W_SCALE, xcg] (n,2)``; the
    trainable part (7 tanh - 7 tanh - linear with 2 outputs) produces the implicit
    ``(Cz, Cm_ref)``, and the fixed layers are the same physics as the WNN's and XNN's.
    Returns ``(model, coef_model)``; ``coef_model`` maps the four inputs to (Cz, Cm_ref).
    """
    keras = load_keras()

    xin, x, q, th, x4 = _split_inputs(keras)
    coef_model = keras.Model(x4, _trunk(keras, x4, mean, var, hidden, "cz_cm_ref", 2),
                             name="wxnn_coefficients")
    c = coef_model(x)
    out = keras.layers.Lambda(
        lambda a: keras.ops.concatenate([_weight_fixed(a[0][:, :1], a[1], a[2]),
                                         _xcg_fixed(a[0][:, 1:2], a[0][:, :1])], axis=1),
        dtype="float64", name="weight_xcg_fixed")([c, q, th])
    return keras.Model(xin, out, name="wxnn"), coef_model


class WXNNModel:
    """The trained one-part WXNN, with the interface of :class:`WBModels`."""

    def __init__(self, wxnn, coef_model, results, envelope=None, norm=None):
        keras = load_keras()

        self.wxnn, self.coef_model, self.results = wxnn, coef_model, results
        self.envelope, self.norm = envelope, norm
        x4 = keras.Input((len(INPUTS),), dtype="float64")
        c = coef_model(x4)
        pick = [keras.layers.Lambda(lambda a, i=i: a[:, i:i + 1], dtype="float64")(c)
                for i in range(2)]
        self.cz_model, self.cm_model = keras.Model(x4, pick[0]), keras.Model(x4, pick[1])

    def predict(self, df):
        x, q, th = _inputs(df)
        out = np.asarray(self.wxnn(np.concatenate([x, q, th], axis=1), training=False), float)
        return out[:, 0] * W_SCALE, out[:, 1]

    def implicit(self, df):
        x, _, _ = _inputs(df)
        c = np.asarray(self.coef_model(x, training=False), float)
        return c[:, 0], c[:, 1]


def fit_wxnn(train, method="lm", seed=0, max_iter=300, epochs=2000, hidden=7,
             noise_weight_lbf=200.0, noise_xcg=0.015):
    """Train the one-part WXNN en bloc on both noisy labels (for comparison).

    The two outputs are weighted by the inverse label-noise variances (each residual
    in units of its own noise), so LM's noise floor is a normalised MSE of 1.
    """
    keras = load_keras()

    from .lm import fit_lm

    if method not in ("lm", "adam"):
        raise WBModelError(f"method must be 'lm' or 'adam', got {method!r}.")
    x, q, th = _inputs(train)
    _check_labels(train)
    xw = np.concatenate([x, q, th], axis=1)
    scale = np.array([noise_weight_lbf / W_SCALE, noise_xcg])
    y = np.stack([train["weight_label_lbf"].to_numpy(float) / W_SCALE,
                  train["xcg_label"].to_numpy(float)], axis=1) / scale
    keras.utils.set_random_seed(int(seed))
    mean, var = x.mean(axis=0), x.var(axis=0)
    wxnn, coef_model = build_wxnn(mean, var, hidden)
    # Start from the label-implied mean coefficients: a random start can put Cz near 0,
    # where the fixed xcg layer Cm/Cz is singular and LM stalls (seen on the quick set).
    cz_lab = -train["weight_label_lbf"].to_numpy(float) * np.cos(th[:, 0]) / (q[:, 0] * S_FT2)
    cm_lab = (train["xcg_label"].to_numpy(float) - XCG_REF) * cz_lab
    last = coef_model.get_layer("cz_cm_ref")
    kernel, _ = last.get_weights()
    last.set_weights([0.1 * kernel, np.array([cz_lab.mean(), cm_lab.mean()])])
    inp = keras.Input((len(INPUTS) + 2,), dtype="float64")
    scaled = keras.Model(inp, keras.layers.Lambda(lambda a: a / scale, dtype="float64")(
        wxnn(inp)))                                          # shares wxnn's weights
    if method == "lm":
        r = fit_lm(scaled, xw, y, max_iter=max_iter, noise_floor=1.0)
        res = {"iterations": r.iterations, "reason": r.reason}
    else:
        scaled.compile(optimizer=keras.optimizers.Adam(1e-2), loss="mse")
        scaled.fit(xw, y, epochs=epochs, batch_size=len(y), verbose=0)
        res = {"epochs": epochs}
    out = np.asarray(wxnn(xw, training=False), float)
    lab = y * scale
    res["rmse_lbf"] = float(np.sqrt(np.mean((out[:, 0] - lab[:, 0]) ** 2)) * W_SCALE)
    res["rmse_cbar"] = float(np.sqrt(np.mean((out[:, 1] - lab[:, 1]) ** 2)))
    return WXNNModel(wxnn, coef_model, {"wxnn": res}, _envelope(train), (mean, var, hidden))


def save_wb_models(models, folder):
    """Save trained networks (:class:`WBModels` or :class:`WXNNModel`) into ``folder``.

    Writes ``wb_weights.npz`` (every layer weight) and ``wb_models.json`` (kind, input
    normalisation, hidden size, envelope, training results), each atomically.
    """
    import dataclasses
    import io
    import json
    from pathlib import Path

    from ..flighttest.storage import atomic_write

    if getattr(models, "norm", None) is None:
        raise WBModelError("these networks carry no build information (train them with "
                           "fit_wb or fit_wxnn to save them).")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    kind = "wxnn" if isinstance(models, WXNNModel) else "wnn_xnn"
    nets = {"wxnn": models.wxnn} if kind == "wxnn" else {"wnn": models.wnn, "xnn": models.xnn}
    arrays = {f"{name}_{i}": w for name, net in nets.items()
              for i, w in enumerate(net.get_weights())}
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write(folder / "wb_weights.npz", lambda f: f.write(buf.getvalue()))
    mean, var, hidden = models.norm
    meta = {"kind": kind, "mean": [float(v) for v in mean], "var": [float(v) for v in var],
            "hidden": int(hidden), "results": models.results,
            "envelope": None if models.envelope is None else dataclasses.asdict(models.envelope),
            "counts": {name: len(net.get_weights()) for name, net in nets.items()}}
    text = json.dumps(meta, indent=1, default=float).encode()
    atomic_write(folder / "wb_models.json", lambda f: f.write(text))
    return folder


def load_wb_models(folder):
    """Load networks saved by :func:`save_wb_models`; they predict identically."""
    import json
    from pathlib import Path

    from .data import WBEnvelope

    folder = Path(folder)
    try:
        meta = json.loads((folder / "wb_models.json").read_text())
        with np.load(folder / "wb_weights.npz") as z:
            arrays = {k: z[k] for k in z.files}
        mean, var, hidden = np.array(meta["mean"]), np.array(meta["var"]), meta["hidden"]
        weights = {name: [arrays[f"{name}_{i}"] for i in range(n)]
                   for name, n in meta["counts"].items()}
    except (OSError, ValueError, KeyError) as err:
        raise WBModelError(f"cannot load weight-and-balance networks from {folder}: {err}.") \
            from None
    env = None if meta["envelope"] is None else WBEnvelope(
        **{k: tuple(v) for k, v in meta["envelope"].items()})
    if meta["kind"] == "wxnn":
        net, coef = build_wxnn(mean, var, hidden)
        net.set_weights(weights["wxnn"])
        return WXNNModel(net, coef, meta["results"], env, (mean, var, hidden))
    wnn, cz_model = build_wnn(mean, var, hidden)
    wnn.set_weights(weights["wnn"])
    xnn, cm_model = build_xnn(cz_model, mean, var, hidden)
    xnn.set_weights(weights["xnn"])
    return WBModels(wnn, cz_model, xnn, cm_model, meta["results"], env, (mean, var, hidden))
