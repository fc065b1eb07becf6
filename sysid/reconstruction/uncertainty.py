"""Standard errors of the compatibility estimates, and the parameters a flight does not
determine.

The covariance is the Cramer-Rao bound of output error (inverse information matrix
with the measurement noise) plus the share of the gyro and accelerometer noise: those
signals drive the integration, so their noise is process noise that output error
partly absorbs into the biases (its random walk looks like a bias). That share is
simulated (:meth:`sysid.reconstruction.problem.Problem.input_noise_response`) and propagated
through the linearised estimator. A parameter whose standard error exceeds
:data:`sysid.reconstruction.parameters.IDENTIFIABLE_STD` counts as undetermined.
"""

import numpy as np

from .parameters import IDENTIFIABLE_STD

__all__ = ["covariance", "unidentified", "standard_errors", "input_noise_cov"]


def covariance(m):
    """``(M^-1, undetermined)``: the inverse information matrix on the directions the
    data determine (eigenvalues of the scaled matrix above 1e-11 of the largest), and
    a mask of the parameters with a share in the others (their variance is infinite)."""
    d = np.diag(m)
    p = d.size
    ok = d > 1e-300
    ci = np.zeros((p, p))
    undetermined = ~ok
    if ok.any():
        sc = 1.0 / np.sqrt(d[ok])
        w, v = np.linalg.eigh(m[np.ix_(ok, ok)] * np.outer(sc, sc))
        good = w > 1e-11 * w.max()
        idx = np.flatnonzero(ok)
        ci[np.ix_(idx, idx)] = ((v[:, good] / w[good]) @ v[:, good].T) * np.outer(sc, sc)
        if not good.all():
            undetermined[idx[np.abs(v[:, ~good]).max(axis=1) > 0.1]] = True
    return ci, undetermined


def unidentified(problem, f, cov, std, fixed):
    """Free flight parameters the data do not determine.

    A vane is judged by its correction ``bias + scale * angle`` over the flight's range
    of the measured angle, whose standard error must stay within
    :data:`IDENTIFIABLE_STD` of the bias: bias and scale are strongly correlated when
    the angle varies little, yet the correction they make is then still determined.
    When it is not, the scale is held first (the bias alone is then usually
    determined), the bias next. Every other parameter, the scale factors included, is
    judged by its own standard error.
    """
    free = problem.free[f]
    k = len(free)
    pos = {n: i for i, n in enumerate(free)}
    bad = {n for n, sd in zip(free, std[:k])
           if not sd <= IDENTIFIABLE_STD[n] and n not in ("alpha_rad", "beta_rad")}
    for vane, ch in (("alpha", 1), ("beta", 2)):
        b_name, k_name = f"{vane}_rad", f"{vane}_scale"
        if b_name not in pos:
            continue
        ib = pos[b_name]
        if not np.isfinite(std[ib]):
            var = np.array([np.inf])
        elif k_name in pos and k_name not in bad:
            ik = pos[k_name]
            angles = np.concatenate([r.y[:, ch] for r in problem.flights[f]])
            a = np.array([angles.min(), angles.max()])
            var = cov[ib, ib] + a * a * cov[ik, ik] + 2 * a * cov[ib, ik]
        else:
            var = np.array([cov[ib, ib]])
        if not np.sqrt(max(var.max(), 0.0)) <= IDENTIFIABLE_STD[b_name]:
            bad.add(k_name if k_name in pos and k_name not in fixed else b_name)
    return bad


def standard_errors(cov, undetermined):
    """Square roots of the diagonal of ``cov`` (p, p); ``inf`` where ``undetermined``."""
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    sd[undetermined] = np.inf
    return sd


def _input_noise_std(rec):
    """White-noise level (6,) of the gyros and accelerometers, from the second
    differences of the measured signals (``var = 6 sigma^2`` for white noise; the
    signals' own curvature is negligible at flight-test sample rates); a robust
    (median) estimate."""
    x = np.concatenate([rec.gyro, rec.accel], axis=1)
    d2 = x[2:] - 2.0 * x[1:-1] + x[:-2]
    return np.median(np.abs(d2), axis=0) / 0.6745 / np.sqrt(6.0)


def input_noise_cov(problem, f, theta, parts, rinv, m_inv, n_draws, rng):
    """Covariance of the estimates caused by the noise of the inputs (gyros and
    accelerometers drive the integration, so their noise is process noise that an
    output-error fit partly absorbs into the biases): ``M^-1 S^T W d`` per simulated
    noise draw ``d``, the sample covariance over the draws."""
    if n_draws < 2:
        return np.zeros_like(m_inv)
    sigma = np.sqrt(np.mean([_input_noise_std(r) ** 2 for r in problem.flights[f]], axis=0))
    resp = problem.input_noise_response(f, theta, sigma, n_draws, rng)
    p = problem.size(f)
    g = np.zeros((p, n_draws))
    for j, ((e, s), d) in enumerate(zip(parts, resp)):
        idx = problem.columns(f, j)
        g[idx] += np.einsum("tcp,tcd->pd", s * rinv[None, :, None], d)
    dtheta = m_inv @ g
    return dtheta @ dtheta.T / n_draws
