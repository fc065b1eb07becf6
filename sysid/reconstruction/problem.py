"""The estimation problem: parameter layout of every flight, batched residuals and
sensitivities.

Every trajectory of every record of every flight of one call, and every
finite-difference perturbation of the integrated parameters (initial states, input
biases), integrates in one NumPy batch (:func:`sysid.reconstruction.model.integrate`);
the output parameters (vanes, wind, delay) have analytic or re-evaluated sensitivities.
"""

import numpy as np

from ..differentiate import DEFAULT_METHOD, differentiate
from .model import earth_group, earth_of, inputs, integrate, outputs, residual
from .parameters import INPUT_BIASES, OUTPUT_PARAMS, WIND, flight_names

__all__ = ["Problem"]

# Finite-difference steps of the integrated parameters (initial states, input biases).
_STEP_STATE = np.array([1e-3, 1e-3, 1e-3, 1e-6, 1e-6, 1e-6, 1e-2])
_STEP_BIAS = np.array([1e-6, 1e-6, 1e-6, 1e-4, 1e-4, 1e-4])
_STEP_WIND, _STEP_DELAY = 1e-2, 1e-4


class Problem:
    """All flights of one estimation: parameter layout, batched residuals and Jacobian.

    Flight ``f``'s parameter vector is ``[free flight parameters, 7 initial states per
    record]``; fixed parameters are held at zero.
    """

    def __init__(self, flights, wind, delay, fixed):
        self.names = flight_names(wind, delay)
        self.flights = flights                              # list of list of Record
        self.fixed = [set(f) for f in fixed]
        self.free = [[n for n in self.names if n not in fx] for fx in self.fixed]

    def size(self, f):
        return len(self.free[f]) + 7 * len(self.flights[f])

    def unpack(self, f, theta):
        """(full flight parameter dict incl. fixed zeros, initial states (R, 7))."""
        k = len(self.free[f])
        full = dict.fromkeys(self.names, 0.0)
        full.update(zip(self.free[f], theta[:k]))
        return full, theta[k:].reshape(-1, 7)

    def initial(self, f):
        x0 = []
        for rec in self.flights[f]:
            vt, a, b = rec.y[0, 0], rec.y[0, 1], rec.y[0, 2]
            x0.append([vt * np.cos(a) * np.cos(b), vt * np.sin(b), vt * np.sin(a) * np.cos(b),
                       rec.y[0, 3], rec.y[0, 4], rec.y[0, 5], rec.y[0, 6]])
        return np.concatenate([np.zeros(len(self.free[f])), np.ravel(x0)])

    def evaluate(self, thetas, jacobian):
        """Residuals (and Jacobians of the model outputs) of flights ``thetas`` (a dict
        flight -> parameter vector). Returns dict flight -> list per record of
        ``(e (T, 7), S (T, 7, p) or None)``."""
        jobs = []               # (flight, record index, record, full params, x0)
        for f, theta in thetas.items():
            full, x0s = self.unpack(f, theta)
            for j, rec in enumerate(self.flights[f]):
                jobs.append((f, j, rec, full, x0s[j]))
        out = {f: [None] * len(self.flights[f]) for f in thetas}
        by_len = {}
        for job in jobs:
            by_len.setdefault((job[2].y.shape[0], job[2].dt, earth_group(job[2])),
                              []).append(job)
        for (n, dt, _), group in by_len.items():
            self._evaluate_group(group, n, dt, jacobian, out)
        return out

    def _evaluate_group(self, group, n, dt, jacobian, out):
        x0s, biases, outp, owners = [], [], [], []
        for gi, (f, j, rec, full, x0) in enumerate(group):
            b = np.array([full[k] for k in INPUT_BIASES])
            o = np.array([full.get(k, 0.0) for k in OUTPUT_PARAMS + WIND + ("delay_s",)])
            pert_b = [k for k in INPUT_BIASES if k not in self.fixed[f]] if jacobian else []
            n_traj = 1 + (7 + len(pert_b) if jacobian else 0)
            xb = np.repeat(x0[None], n_traj, 0)
            bb = np.repeat(b[None], n_traj, 0)
            if jacobian:
                xb[1:8] += np.diag(_STEP_STATE)
                for i, k in enumerate(pert_b):
                    bb[8 + i, INPUT_BIASES.index(k)] += _STEP_BIAS[INPUT_BIASES.index(k)]
            x0s.append(xb)
            biases.append(bb)
            outp.append(np.repeat(o[None], n_traj, 0))
            owners.append((gi, n_traj, pert_b))
        x0s, biases, outp = (np.concatenate(a) for a in (x0s, biases, outp))
        recs = [g[2] for g in group]
        counts = [o[1] for o in owners]
        # Inputs per trajectory: each record's rows repeated for its trajectories.
        u = np.concatenate([inputs(rec, bb) for rec, bb in
                            zip(recs, np.split(biases, np.cumsum(counts)[:-1]))], axis=2)
        g, earth = earth_of(recs, counts)
        xs = integrate(x0s.T.copy(), u, dt, g, earth)
        y = outputs(xs, outp, dt)
        start = 0
        for (gi, n_traj, pert_b), (f, j, rec, full, x0) in zip(owners, group):
            yr = y[:, :, start:start + n_traj]
            e = residual(rec.y, yr[:, :, :1])[:, :, 0]
            if not jacobian:
                out[f][j] = (e, None)
                start += n_traj
                continue
            cols = {}
            for i in range(7):
                cols[("x", i)] = (yr[:, :, 1 + i] - yr[:, :, 0]) / _STEP_STATE[i]
            for i, k in enumerate(pert_b):
                cols[k] = (yr[:, :, 8 + i] - yr[:, :, 0]) / _STEP_BIAS[INPUT_BIASES.index(k)]
            xs0 = xs[:, :, start:start + 1]
            o0 = outp[start:start + 1]
            y0 = yr[:, :, :1]
            for name in self.free[f]:
                if name in INPUT_BIASES:
                    continue
                if name in OUTPUT_PARAMS:
                    s = np.zeros(y0.shape[:2])
                    if name in ("alpha_rad", "beta_rad"):
                        s[:, 1 if name == "alpha_rad" else 2] = 1.0
                    else:
                        ch = 1 if name == "alpha_scale" else 2
                        bias = o0[0, 0 if ch == 1 else 2]
                        s[:, ch] = (y0[:, ch, 0] - bias) / (1.0 + o0[0, ch])
                    cols[name] = s
                    continue
                step = _STEP_WIND if name in WIND else _STEP_DELAY
                op = o0.copy()
                op[0, 4 + WIND.index(name) if name in WIND else 7] += step
                cols[name] = (outputs(xs0, op, dt) - y0)[:, :, 0] / step
            # The record's columns only: free flight parameters, then its 7 states
            # (``self.columns`` maps them into the flight's vector).
            k = len(self.free[f])
            s = np.empty((n, 7, k + 7))
            for c, name in enumerate(self.free[f]):
                s[:, :, c] = cols[name]
            for i in range(7):
                s[:, :, k + i] = cols[("x", i)]
            out[f][j] = (e, s)
            start += n_traj

    def columns(self, f, j):
        """Indices of record ``j``'s Jacobian columns in flight ``f``'s vector."""
        k = len(self.free[f])
        return np.r_[np.arange(k), k + 7 * j + np.arange(7)]

    def input_noise_response(self, f, theta, sigma, n_draws, rng):
        """Output deviations (T, 7, n_draws) per record caused by white noise of standard
        deviation ``sigma`` (6,) on the gyros and accelerometers, by simulation (first
        order in the noise, which is small)."""
        full, x0s = self.unpack(f, theta)
        b = np.array([full[k] for k in INPUT_BIASES])
        o = np.array([full.get(k, 0.0) for k in OUTPUT_PARAMS + WIND + ("delay_s",)])
        recs = self.flights[f]
        prepared = []
        for j, rec in enumerate(recs):
            n = rec.y.shape[0]
            u = inputs(rec, b[None])                                         # (T, 6, 1)
            # The noise enters the rates, the specific forces and, through the rates'
            # derivative, the accelerometer's lever-arm transfer (with the 4 ft of the
            # default position, the largest share in ay and az).
            ng = rng.standard_normal((n, n_draws, 3)) * sigma[:3]
            na = rng.standard_normal((n, n_draws, 3)) * sigma[3:]
            wd = rec.omega_dot[:, None, :] + differentiate(ng, rec.dt, method=DEFAULT_METHOD,
                                                           axis=0).derivative
            un = inputs(rec, np.repeat(b[None], n_draws, 0), rec.gyro[:, None, :] + ng,
                         rec.accel[:, None, :] + na, wd)
            prepared.append(np.concatenate([u, un], axis=2))
        # Records of one length and rate integrate together, at most ~4096 trajectories
        # at a time (memory).
        out = [None] * len(recs)
        groups = {}
        for j, rec in enumerate(recs):
            groups.setdefault((rec.y.shape[0], rec.dt, earth_group(rec)), []).append(j)
        per = max(1, 4096 // (n_draws + 1))
        for (n, dt, _), idx in groups.items():
            for c in range(0, len(idx), per):
                chunk = idx[c:c + per]
                ub = np.concatenate([prepared[j] for j in chunk], axis=2)
                x0 = np.concatenate([np.repeat(x0s[j][:, None], n_draws + 1, 1)
                                     for j in chunk], axis=1)
                g, earth = earth_of([recs[j] for j in chunk], [n_draws + 1] * len(chunk))
                xs = integrate(x0, ub, dt, g, earth)
                y = outputs(xs, np.repeat(o[None], xs.shape[2], 0), dt)
                for k, j in enumerate(chunk):
                    yj = y[:, :, k * (n_draws + 1):(k + 1) * (n_draws + 1)]
                    d = yj[:, :, 1:] - yj[:, :, :1]
                    d[:, 5] = (d[:, 5] + np.pi) % (2 * np.pi) - np.pi
                    out[j] = d
        return out
