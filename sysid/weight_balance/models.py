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

__all__ = ["INPUTS", "W_SCALE", "ENSEMBLE_MEMBERS", "ENSEMBLE_SEED_STRIDE", "build_wnn",
           "build_xnn", "build_wxnn", "fit_wb", "fit_wb_ensemble", "ensemble_seeds",
           "fit_wxnn", "WBModels", "WBEnsemble", "WXNNModel", "WBModelError",
           "save_wb_models", "load_wb_models", "saved_wb_record", "CODE_SCOPE"]

#: Network inputs (columns of :func:`sysid.weight_balance.data.wb_trims`), in order.
INPUTS = ("mach", "alpha_deg", "elevator_deg", "gamma_deg")
W_SCALE = 24000.0
#: Reference area (ft^2) and reference point (cbar) of the fixed layers: the plant's.
S_FT2 = float(AircraftParams().s_ft2)
XCG_REF = float(AircraftParams().xcg_ref)
#: Members of the ensemble (:func:`fit_wb_ensemble`; this project's extension of the
#: paper's single networks), chosen a priori.
ENSEMBLE_MEMBERS = 5
#: Member ``k`` of an ensemble with run seed ``s`` is trained with seed ``s + 1000 k``
#: (:func:`ensemble_seeds`): member 0 is the single network of the same seed.
ENSEMBLE_SEED_STRIDE = 1000
#: The :func:`sysid.provenance.code_fingerprint` scope of saved networks.
CODE_SCOPE = "weight_balance"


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


def _check_members(members):
    if isinstance(members, bool) or not isinstance(members, (int, np.integer)) \
            or members < 1:
        raise WBModelError(f"an ensemble needs an integer number of members >= 1, got "
                           f"{members!r}.")
    return int(members)


def ensemble_seeds(seed, members=ENSEMBLE_MEMBERS):
    """The training seeds of the members of an ensemble.

    Parameters
    ----------
    seed : int
        The run seed (>= 0).
    members : int
        The number of members K (>= 1).

    Returns
    -------
    tuple of int
        ``seed + ENSEMBLE_SEED_STRIDE * k`` for ``k = 0 .. K-1``: member 0 is the single
        network :func:`fit_wb` trains with ``seed``, and run seeds below
        :data:`ENSEMBLE_SEED_STRIDE` give disjoint sets of members.

    Raises
    ------
    WBModelError
        ``members`` is not an integer >= 1, or ``seed`` is not an integer >= 0.
    """
    members = _check_members(members)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise WBModelError(f"the seed must be an integer >= 0, got {seed!r}.")
    return tuple(int(seed) + ENSEMBLE_SEED_STRIDE * k for k in range(members))


class _MeanOfModels:
    """The mean of several Keras models' outputs, called like a Keras model."""

    def __init__(self, models):
        self.models = tuple(models)

    def __call__(self, x, training=False):
        keras = load_keras()

        outs = [m(x, training=training) for m in self.models]
        if len(outs) == 1:
            return outs[0]
        return keras.ops.mean(keras.ops.stack(outs, axis=0), axis=0)


class WBEnsemble:
    """An ensemble of trained WNN+XNN pairs, with the interface of :class:`WBModels`.

    The ensemble's implicit coefficients are the members' means,
    ``Cz = mean_k Cz_k`` and ``Cm_ref = mean_k Cm_ref_k`` (each of shape (n,)), and the
    fixed layers are applied to them: ``W = -qbar S Cz / cos(theta)`` (lbf; the mean of
    the members' weights, since the layer is linear in Cz) and
    ``xcg = xcg_ref + Cm_ref / Cz`` (fraction of cbar). The ensemble is therefore itself
    a structured network: its weight, c.g., neutral point
    (:func:`sysid.weight_balance.neutral_point.neutral_points`, through
    :attr:`cz_model` and :attr:`cm_model`) and in-flight estimates
    (:func:`sysid.weight_balance.inflight.estimate_weight_balance`) all follow from the
    same averaged Cz and Cm_ref.

    Parameters
    ----------
    members : sequence of WBModels
        The trained pairs (at least one), trained on the same training set.
    seeds : sequence of int, optional
        The seed each member was trained with (recorded in :attr:`results`).

    Attributes
    ----------
    members : tuple of WBModels
    seeds : tuple of int or None
    envelope : WBEnvelope or None
        The training envelope, the members' (they must agree).
    results : dict
        ``{"members": [member results...], "seeds": [...]}``; each member's results are
        those of :func:`fit_wb` (iterations, stopping reason, RMSE of WNN and XNN).
    cz_model, cm_model : callable
        ``model(x, training=False)``: ``(n, 4)`` inputs :data:`INPUTS` -> ``(n, 1)``
        tensor of the members' mean implicit Cz and Cm_ref, called as the Keras
        ``cz_model`` and ``cm_model`` of :class:`WBModels` are (differentiable by
        ``tf.GradientTape``, for the neutral point).

    Raises
    ------
    WBModelError
        No members, a member that is not a :class:`WBModels`, or members with
        different training envelopes.
    """

    def __init__(self, members, seeds=None):
        members = tuple(members)
        if not members:
            raise WBModelError("an ensemble needs at least one member.")
        bad = [k for k, m in enumerate(members) if not isinstance(m, WBModels)]
        if bad:
            raise WBModelError(f"ensemble members must be WBModels (fit_wb), member(s) {bad} "
                               "are not.")
        if any(m.envelope != members[0].envelope for m in members[1:]):
            raise WBModelError("the ensemble members were trained on different training "
                               "sets (their envelopes differ).")
        if seeds is not None:
            seeds = tuple(int(s) for s in seeds)
            if len(seeds) != len(members):
                raise WBModelError(f"{len(seeds)} seeds for {len(members)} members.")
        self.members, self.seeds = members, seeds
        self.envelope = members[0].envelope
        self.results = {"members": [m.results for m in members],
                        "seeds": None if seeds is None else list(seeds)}
        self.cz_model = _MeanOfModels([m.cz_model for m in members])
        self.cm_model = _MeanOfModels([m.cm_model for m in members])

    def __len__(self):
        return len(self.members)

    def member_predictions(self, df):
        """Each member's weight and c.g.

        Parameters
        ----------
        df : pandas.DataFrame
            Columns :data:`INPUTS` (or ``gamma_rad`` for ``gamma_deg``), ``qbar_psf``
            and ``theta_rad``; n rows.

        Returns
        -------
        weight_lbf, xcg : numpy.ndarray
            Shape (K, n): weight in lbf and c.g. in fractions of cbar, one row per member.
        """
        pred = [m.predict(df) for m in self.members]
        return np.stack([p[0] for p in pred]), np.stack([p[1] for p in pred])

    def predict(self, df):
        """Weight (lbf) and c.g. (fraction of cbar) from the members' mean Cz and Cm_ref.

        Parameters
        ----------
        df : pandas.DataFrame
            As :meth:`member_predictions`; n rows.

        Returns
        -------
        weight_lbf, xcg : numpy.ndarray
            Shape (n,) each. The weight is the mean of the members' weights (equal to
            the fixed layer on the mean Cz); ``xcg = xcg_ref + mean(Cm_ref) / mean(Cz)``.
            With one member both equal that member's :meth:`WBModels.predict`.
        """
        x, _, _ = _inputs(df)
        w = np.mean([m.predict(df)[0] for m in self.members], axis=0)
        cz, cm = self._implicit(x)
        return w, XCG_REF + cm / cz

    def _implicit(self, x):
        cz = np.mean([np.asarray(m.cz_model(x, training=False), float)[:, 0]
                      for m in self.members], axis=0)
        cm = np.mean([np.asarray(m.cm_model(x, training=False), float)[:, 0]
                      for m in self.members], axis=0)
        return cz, cm

    def implicit(self, df):
        """The mean implicit coefficients (Cz, Cm_ref) of the members, shape (n,) each."""
        x, _, _ = _inputs(df)
        return self._implicit(x)


def fit_wb_ensemble(train, members=ENSEMBLE_MEMBERS, seed=0, method="lm", **kwargs):
    """Train an ensemble of WNN+XNN pairs from seeds derived from one run seed.

    Member ``k`` is :func:`fit_wb` with ``seed + ENSEMBLE_SEED_STRIDE * k``
    (:func:`ensemble_seeds`) on the same training set and labels, so the members differ
    only in their initial weights; all randomness follows from ``seed``. The members
    are trained one after the other.

    Parameters
    ----------
    train : pandas.DataFrame
        The training trims with noisy labels (:func:`sysid.weight_balance.data.wb_trims`).
    members : int
        The number of members K (>= 1); the default :data:`ENSEMBLE_MEMBERS` was chosen
        a priori.
    seed : int
        The run seed (>= 0).
    method : {'lm', 'adam'}
        The training method of every member (:func:`fit_wb`).
    **kwargs
        Further arguments of :func:`fit_wb` (``max_iter``, ``epochs``, ``hidden``,
        ``noise_weight_lbf``, ``noise_xcg``).

    Returns
    -------
    WBEnsemble
        With one member it predicts exactly as ``fit_wb(train, seed=seed)``.

    Raises
    ------
    WBModelError
        ``members`` is not an integer >= 1, a bad seed or method, or bad training data.
    """
    seeds = ensemble_seeds(seed, members)
    return WBEnsemble([fit_wb(train, method=method, seed=s, **kwargs) for s in seeds], seeds)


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


def _net_arrays(models, prefix=""):
    """(kind, {file key: array}, {network: number of arrays}) of one trained model."""
    kind = "wxnn" if isinstance(models, WXNNModel) else "wnn_xnn"
    nets = {"wxnn": models.wxnn} if kind == "wxnn" else {"wnn": models.wnn, "xnn": models.xnn}
    arrays = {f"{prefix}{name}_{i}": w for name, net in nets.items()
              for i, w in enumerate(net.get_weights())}
    return kind, arrays, {name: len(net.get_weights()) for name, net in nets.items()}


def _build_meta(models):
    if getattr(models, "norm", None) is None:
        raise WBModelError("these networks carry no build information (train them with "
                           "fit_wb or fit_wxnn to save them).")
    mean, var, hidden = models.norm
    return {"mean": [float(v) for v in mean], "var": [float(v) for v in var],
            "hidden": int(hidden)}


def save_wb_models(models, folder, provenance=None):
    """Save trained networks (:class:`WBModels`, :class:`WXNNModel` or
    :class:`WBEnsemble`) into ``folder``.

    Writes ``wb_weights.npz`` (every layer weight; an ensemble's member ``k`` under the
    prefix ``m{k}_``) and then ``wb_models.json`` (kind, input normalisation, hidden
    size, envelope, training results; for an ensemble one entry per member and the
    seeds; ``code_fingerprint``, the :func:`sysid.provenance.code_fingerprint` of the
    weight-and-balance code that saved them; ``provenance``), each atomically.

    Parameters
    ----------
    models : WBModels, WXNNModel or WBEnsemble
    folder : path-like
        Created if missing.
    provenance : dict, optional
        The record stored with the networks (default: :func:`sysid.provenance.provenance`
        of this process, ending now).

    Raises
    ------
    WBModelError
        The networks carry no build information (not trained by :func:`fit_wb`,
        :func:`fit_wxnn` or :func:`fit_wb_ensemble`).
    """
    import dataclasses
    import io
    import json
    from pathlib import Path

    from .. import provenance as prov
    from ..io import atomic_write

    if isinstance(models, WBEnsemble):
        arrays, members = {}, []
        for k, m in enumerate(models.members):
            entry = _build_meta(m)
            _, a, counts = _net_arrays(m, f"m{k}_")
            arrays.update(a)
            members.append({**entry, "results": m.results, "counts": counts})
        meta = {"kind": "wnn_xnn_ensemble", "seeds": models.seeds, "members": members}
    else:
        meta = _build_meta(models)
        kind, arrays, counts = _net_arrays(models)
        meta = {"kind": kind, **meta, "results": models.results, "counts": counts}
    meta["envelope"] = (None if models.envelope is None
                        else dataclasses.asdict(models.envelope))
    # Loaders compare the fingerprint with the running code: changed code retrains.
    meta["code_fingerprint"] = prov.code_fingerprint(CODE_SCOPE)
    meta["provenance"] = provenance if provenance is not None else prov.provenance()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write(folder / "wb_weights.npz", lambda f: f.write(buf.getvalue()))
    text = json.dumps(meta, indent=1, default=float).encode()
    atomic_write(folder / "wb_models.json", lambda f: f.write(text))
    return folder


def _load_pair(entry, arrays, env, prefix=""):
    mean, var, hidden = np.array(entry["mean"]), np.array(entry["var"]), entry["hidden"]
    weights = {name: [arrays[f"{prefix}{name}_{i}"] for i in range(n)]
               for name, n in entry["counts"].items()}
    if entry.get("kind") == "wxnn":
        net, coef = build_wxnn(mean, var, hidden)
        net.set_weights(weights["wxnn"])
        return WXNNModel(net, coef, entry["results"], env, (mean, var, hidden))
    wnn, cz_model = build_wnn(mean, var, hidden)
    wnn.set_weights(weights["wnn"])
    xnn, cm_model = build_xnn(cz_model, mean, var, hidden)
    xnn.set_weights(weights["xnn"])
    return WBModels(wnn, cz_model, xnn, cm_model, entry["results"], env, (mean, var, hidden))


def saved_wb_record(folder):
    """The code fingerprint and provenance of the networks saved in ``folder``.

    Parameters
    ----------
    folder : path-like
        A folder written by :func:`save_wb_models`.

    Returns
    -------
    dict
        ``code_fingerprint`` (str, or None for networks saved before it was recorded or
        an unreadable ``wb_models.json``), ``current`` (the running code's fingerprint),
        ``stale`` (True unless the two agree) and ``provenance`` (dict or None).
    """
    import json
    from pathlib import Path

    from ..provenance import code_fingerprint

    try:
        meta = json.loads((Path(folder) / "wb_models.json").read_text())
    except (OSError, ValueError):
        meta = {}
    meta = meta if isinstance(meta, dict) else {}
    saved, current = meta.get("code_fingerprint"), code_fingerprint(CODE_SCOPE)
    return {"code_fingerprint": saved, "current": current, "stale": saved != current,
            "provenance": meta.get("provenance")}


def load_wb_models(folder):
    """Load networks saved by :func:`save_wb_models`; they predict identically.

    Returns
    -------
    WBModels, WXNNModel or WBEnsemble
        As saved.

    Raises
    ------
    WBModelError
        The folder holds no saved networks, or a file is unreadable or incomplete.
    """
    import json
    from pathlib import Path

    from .data import WBEnvelope

    folder = Path(folder)
    try:
        meta = json.loads((folder / "wb_models.json").read_text())
        with np.load(folder / "wb_weights.npz") as z:
            arrays = {k: z[k] for k in z.files}
        env = None if meta["envelope"] is None else WBEnvelope(
            **{k: tuple(v) for k, v in meta["envelope"].items()})
        if meta["kind"] == "wnn_xnn_ensemble":
            members = [_load_pair(e, arrays, env, f"m{k}_")
                       for k, e in enumerate(meta["members"])]
            return WBEnsemble(members, meta["seeds"])
        return _load_pair(meta, arrays, env)
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise WBModelError(f"cannot load weight-and-balance networks from {folder}: {err}.") \
            from None
