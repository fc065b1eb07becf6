"""The output-error solver: maximum likelihood with unknown diagonal noise covariance, by
relaxation and Levenberg-Marquardt steps, every flight at once.

Jategaonkar, *Flight Vehicle System Identification*, ch. 4 and 10: each iteration sets
the noise covariance to the residuals' mean squares, then takes a damped Gauss-Newton
step on the weighted cost (Marquardt scaling); the small normal equations are solved
per flight.
"""

import numpy as np

from ..errors import CompatError

__all__ = ["normal_equations", "fit_flights"]

# Floors of the noise variance per observed channel (ideal sensors leave only the
# integration error, which must not become an infinite weight).
_R_FLOOR = np.array([1e-6, 1e-12, 1e-12, 1e-12, 1e-12, 1e-12, 1e-4]) ** 2


def normal_equations(problem, f, parts, rinv):
    """Cost, gradient and information matrix of flight ``f`` from its record parts."""
    p = problem.size(f)
    cost, g, m = 0.0, np.zeros(p), np.zeros((p, p))
    for j, (e, s) in enumerate(parts):
        cost += float(np.sum(e * e * rinv))
        if s is not None:
            idx = problem.columns(f, j)
            sw = s * rinv[None, :, None]
            g[idx] += np.einsum("tcp,tc->p", sw, e)
            m[np.ix_(idx, idx)] += np.einsum("tcp,tcq->pq", sw, s)
    return cost, g, m


def _noise_cov(parts):
    sq = sum(np.sum(e * e, axis=0) for e, _ in parts)
    n = sum(e.shape[0] for e, _ in parts)
    return np.maximum(sq / n, _R_FLOOR)


def _solve(m, g, mu):
    d = np.diag(m).copy()
    d = np.maximum(d, 1e-12 * max(d.max(), 1e-300))
    return np.linalg.solve(m + mu * np.diag(d), g)


def fit_flights(problem, max_iter, tol):
    """Relaxation + Levenberg-Marquardt, all flights at once. Returns per flight
    ``(theta, parts, rinv, iterations)``.

    Each iteration fixes the noise covariance at the residuals' mean squares, then
    finds a step that lowers the weighted cost (raising the damping until one does);
    a flight stops when the step lowers its cost by less than ``tol`` (relative), or
    when no step lowers it.
    """
    nf = len(problem.flights)
    theta = {f: problem.initial(f) for f in range(nf)}
    mu = dict.fromkeys(range(nf), 1e-3)
    active = set(range(nf))
    iters = dict.fromkeys(range(nf), 0)
    parts = problem.evaluate(theta, jacobian=True)
    rinv = {}
    for f in range(nf):
        _check_finite(problem, f, parts[f])
        rinv[f] = 1.0 / _noise_cov(parts[f])
    for _ in range(max_iter):
        if not active:
            break
        steps = {f: normal_equations(problem, f, parts[f], rinv[f]) for f in active}
        pending, accepted = set(active), {}
        for _try in range(14):
            if not pending:
                break
            trial = {f: theta[f] + _solve(steps[f][2], steps[f][1], mu[f]) for f in pending}
            res = problem.evaluate(trial, jacobian=False)
            for f in list(pending):
                c_new = sum(float(np.sum(e * e * rinv[f])) for e, _ in res[f])
                if np.isfinite(c_new) and c_new <= steps[f][0]:
                    theta[f] = trial[f]
                    mu[f] = max(mu[f] / 10.0, 1e-10)
                    pending.discard(f)
                    accepted[f] = c_new
                else:
                    mu[f] *= 10.0
        active -= pending            # no step lowers the cost: at the optimum
        new = problem.evaluate({f: theta[f] for f in accepted}, jacobian=True)
        for f, c_new in accepted.items():
            iters[f] += 1
            parts[f] = new[f]
            _check_finite(problem, f, parts[f])
            rinv[f] = 1.0 / _noise_cov(parts[f])
            if steps[f][0] - c_new <= tol * steps[f][0]:
                active.discard(f)
    if active:
        names = ", ".join(_flight_label(problem, f) for f in sorted(active))
        raise CompatError(f"the compatibility estimate did not converge in {max_iter} "
                          f"iterations ({names}); the records may not be kinematically "
                          "consistent (units, sign conventions, accelerometer position).")
    return {f: (theta[f], parts[f], rinv[f], iters[f]) for f in range(nf)}


def _flight_label(problem, f):
    return "flight of " + ", ".join(repr(r.log.name) for r in problem.flights[f])


def _check_finite(problem, f, parts):
    for (e, s), rec in zip(parts, problem.flights[f]):
        if not np.isfinite(e).all() or (s is not None and not np.isfinite(s).all()):
            raise CompatError(f"the kinematic reconstruction of log {rec.log.name!r} diverged "
                              "(non-finite states): check the units of the rates and "
                              "accelerations and the accelerometer position.")
