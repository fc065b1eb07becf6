"""Data compatibility check: flight-path reconstruction by output error.

The measured specific forces and angular rates drive the kinematic equations of a rigid
body (over the F-16 plant's flat Earth, the same equations the plant integrates, with its
gravity ``G_DYNAMICS_FPS2``; over a round, rotating one, with the log's local gravity and
the Earth's rotation, below); the integrated airspeed, angles of attack and sideslip, Euler
angles and altitude are fitted to the measured ones. The unknowns are

* per record, the initial states ``u, v, w`` (body-axis velocity, ft/s), ``phi, theta,
  psi`` (rad) and ``h`` (ft);
* per flight (records that share one instrumentation system), the additive biases of
  the rate gyros and accelerometers, the bias and scale factor of the alpha and beta
  vanes, optionally a constant wind (north, east, down; ft/s) and a time delay of the
  air-data channels (s).

Sensor model (the convention of :mod:`sysid.flighttest.sensors`)::

    measured = (1 + scale) * true + bias          (alpha_rad, beta_rad)
    measured = true + bias                        (p, q, r, ax, ay, az)

Kinematics, body axes, ``(u, v, w)`` the inertial velocity; the inputs are the
measured rates and specific forces less their biases, the specific force moved from
the accelerometer at ``meta['accel_pos_ft']`` to the c.g. with the derivative of the
measured rates::

    u' = r v - q w - g sin(theta) + ax        phi'   = p + tan(theta) (q sin(phi) + r cos(phi))
    v' = p w - r u + g cos(theta) sin(phi) + ay   theta' = q cos(phi) - r sin(phi)
    w' = q u - p v + g cos(theta) cos(phi) + az   psi'   = (q sin(phi) + r cos(phi)) / cos(theta)
    h' = u sin(theta) - v sin(phi) cos(theta) - w cos(phi) cos(theta)

and the air-relative velocity is ``(u, v, w)`` less the wind in body axes, from which
``V``, ``alpha = atan2(w_a, u_a)`` and ``beta = asin(v_a / V)``.

``g`` is each record's gravity (:func:`~sysid.reconstruction.records.local_gravity`).
Over a rotating Earth (the log's ``latitude_deg``, ``earth_rotation``), the gyros read
``w_ib``, the body's rate against inertial space: the Euler-angle equations take
``w_ib - C_bn (w_ie + w_en)`` (the Earth's rate and the transport rate of the NED frame,
``sysid.earth``), and the velocity equation takes ``-(w_ib + C_bn w_ie) x v`` in place of
``-w x v`` (the Coriolis term). ``docs/compatibility.md`` gives what each assumption
costs.

Estimation: maximum likelihood with unknown diagonal noise covariance, by the
relaxation strategy (Jategaonkar, *Flight Vehicle System Identification*, ch. 4 and
10): each iteration updates the covariance from the residuals, then takes a
Levenberg-Marquardt step on the weighted least-squares cost. The integration (RK4 on
the sample grid, inputs linear between samples) runs as one NumPy batch over every
record of every flight and every finite-difference perturbation; the small normal
equations are solved per flight. The standard errors are the Cramer-Rao bounds of the
measurement noise plus the share of the gyro and accelerometer noise: those drive the
integration, so their noise is process noise that output error partly absorbs into
the biases (its random walk looks like a bias); that share is computed by simulating
draws of the input noise (its level estimated from the measured signals) through the
linearised estimator. Without it, the gyro-bias bounds are about 10 times too small
(``docs/compatibility.md`` gives the measurement). The plain bounds are reported as
``std_white``.

A parameter the flight does not determine (standard error above
:data:`IDENTIFIABLE_STD`; for a vane, of its correction over the flight's angles), e.g.
the sideslip vane in a wings-level short period, is flagged, held at zero and the rest
re-estimated; it is listed in ``unidentifiable``. ``docs/compatibility.md`` states the
assumptions.
"""

import zlib

import numpy as np

from ..errors import CompatError
from ..flighttest.flightlog import FlightLog
from .parameters import flight_names
from .problem import Problem
from .records import read_record
from .result import build_result
from .solver import fit_flights, normal_equations
from .uncertainty import covariance, input_noise_cov, standard_errors, unidentified

__all__ = ["reconstruct", "reconstruct_flights", "correct_logs", "group_by_flight"]


def reconstruct(log_or_logs, *, wind=False, delay=False, fixed=(), max_iter=50, tol=1e-7,
                n_draws=64, seed=0, earth_rotation=None):
    """Estimate the sensor errors of one flight and correct its logs.

    Parameters
    ----------
    log_or_logs : FlightLog or sequence of FlightLog
        One record, or several records of the same flight (one instrumentation
        system: they share the sensor errors, each has its own initial state). Any
        sample rate; the accelerometer position is read from each log's meta.
    wind : bool
        Estimate a constant wind (north, east, down). Off by default: the project's
        simulator flies in still air, and a wind needs heading changes to be told apart
        from the vane biases.
    delay : bool
        Estimate one time delay of the air-data channels (airspeed, alpha, beta,
        altitude) relative to the inertial ones.
    fixed : iterable of str
        Flight parameters held at zero (e.g. ``("alpha_scale", "beta_scale")``).
    max_iter : int
        Gauss-Newton iterations at most.
    tol : float
        Relative change of the cost at which the iterations stop.
    n_draws : int
        Simulated draws of the gyro and accelerometer noise (its level estimated from
        the measured signals) that give its share of the standard errors; 0 leaves it
        out (the Cramer-Rao bounds of output error then underestimate the gyro and
        accelerometer bias errors several times over).
    seed : int
        Seed of those draws (with the flight's first record name).
    earth_rotation : bool or None
        Model the rotating Earth under each record: the gyros read the body's inertial
        rate, from which the Earth's and the transport rate are taken out, and the
        velocity equation gains the Coriolis term. True needs ``meta['latitude_deg']``;
        None (default) models it for the logs that give their latitude; False never.
        The gravity is always the record's own (:func:`~sysid.reconstruction.records.
        local_gravity`: the log's ``gravity_fps2``, its latitude's normal gravity, or the
        F-16 plant's 32.17 ft/s^2).

    Returns
    -------
    CompatResult

    Raises
    ------
    CompatError
        A record too short, a reconstruction that diverges or does not converge, or a
        fit whose residuals show the kinematic model does not hold.
    FlightLogError
        A missing column or metadata entry, NaN, a bad time base.
    """
    logs = [log_or_logs] if isinstance(log_or_logs, FlightLog) else list(log_or_logs)
    return reconstruct_flights([logs], wind=wind, delay=delay, fixed=fixed,
                               max_iter=max_iter, tol=tol, n_draws=n_draws, seed=seed,
                               earth_rotation=earth_rotation)[0]


def reconstruct_flights(flights, *, wind=False, delay=False, fixed=(), max_iter=50, tol=1e-7,
                        n_draws=64, seed=0, earth_rotation=None):
    """:func:`reconstruct` for several flights at once, as one batch.

    Parameters
    ----------
    flights : sequence of sequence of FlightLog
        Each inner sequence is one flight (records sharing their sensor errors); see
        :func:`group_by_flight`. The flights are independent estimates, computed
        together (one vectorised integration per iteration).
    wind, delay, fixed, max_iter, tol, n_draws, seed, earth_rotation
        As :func:`reconstruct`, for every flight.

    Returns
    -------
    list of CompatResult
        One per flight, equal (to the solver's tolerance) to :func:`reconstruct` of
        that flight alone.
    """
    flights = [[f] if isinstance(f, FlightLog) else list(f) for f in flights]
    if not flights or any(not f for f in flights):
        raise CompatError("reconstruct needs at least one flight with at least one log.")
    names = flight_names(wind, delay)
    fixed = set(fixed)
    unknown = fixed - set(names)
    if unknown:
        raise CompatError(f"unknown parameter(s) {sorted(unknown)} to fix; valid: {names}.")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
        raise CompatError(f"max_iter must be a positive integer, got {max_iter!r}.")
    if isinstance(n_draws, bool) or not isinstance(n_draws, int) or n_draws < 0:
        raise CompatError(f"n_draws must be a non-negative integer, got {n_draws!r}.")
    if not (np.isfinite(tol) and tol > 0):
        raise CompatError(f"tol must be a positive number, got {tol!r}.")
    if earth_rotation not in (None, True, False):
        raise CompatError(f"earth_rotation must be True, False or None (when the log gives "
                          f"its latitude), got {earth_rotation!r}.")
    for f in flights:
        for log in f:
            if not isinstance(log, FlightLog):
                raise CompatError(f"expected FlightLog objects, got {type(log).__name__}.")
    recs = [[read_record(log, len(names) + 7 * len(f), earth_rotation) for log in f]
            for f in flights]
    fixed_f = [set(fixed) for _ in flights]
    flagged = [set() for _ in flights]
    done = [None] * len(flights)
    todo = list(range(len(flights)))
    for _round in range(4):
        if not todo:
            break
        problem = Problem([recs[i] for i in todo], wind, delay, [fixed_f[i] for i in todo])
        fits = fit_flights(problem, max_iter, tol)
        again = []
        for f, i in enumerate(todo):
            theta, parts, rinv, it = fits[f]
            m_inv, undetermined = covariance(normal_equations(problem, f, parts, rinv)[2])
            # The generator depends on the seed and the flight only, so that a flight
            # estimated alone or in a batch draws the same noise.
            rng = np.random.default_rng([int(seed), zlib.crc32(flights[i][0].name.encode())])
            cov = m_inv + input_noise_cov(problem, f, theta, parts, rinv, m_inv, n_draws, rng)
            bad = unidentified(problem, f, cov, standard_errors(cov, undetermined), fixed_f[i])
            done[i] = (problem, f, fits[f], (m_inv, cov, undetermined))
            if bad and _round < 3:
                flagged[i] |= bad
                fixed_f[i] |= bad
                again.append(i)
        todo = again
    return [build_result(*done[i], flagged[i], wind, delay) for i in range(len(flights))]


def correct_logs(logs, **options):
    """Correct every log by the compatibility check of its flight.

    Parameters
    ----------
    logs : sequence of FlightLog
        Grouped into flights by :func:`group_by_flight`.
    **options
        Passed to :func:`reconstruct_flights`.

    Returns
    -------
    corrected : list of FlightLog
        In the order of ``logs``.
    results : list of CompatResult
        One per flight, in the order of first appearance.
    """
    logs = list(logs)
    flights = group_by_flight(logs)
    results = reconstruct_flights(flights, **options)
    by_id = {}
    for flight, res in zip(flights, results):
        for log, fixed in zip(flight, res.logs):
            by_id[id(log)] = fixed
    return [by_id[id(log)] for log in logs], results


def group_by_flight(logs, key="flight"):
    """Records grouped into flights by ``meta[key]``; a record without it is a flight of
    its own (simulated records draw their sensor errors each). Order is kept."""
    groups, order = {}, []
    for i, log in enumerate(logs):
        k = log.meta.get(key)
        k = ("record", i) if k is None else ("flight", str(k))
        if k not in groups:
            groups[k] = []
            order.append(k)
        groups[k].append(log)
    return [groups[k] for k in order]
