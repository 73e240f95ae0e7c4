"""The gain-scheduled linear-quadratic regulator over the steady-state feedforward."""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm, solve_discrete_are

from rover_gym.analysis import steady_state

from .feedforward import SteadyStateFeedforward

# conventional steering on soil: the share of each period's new steering command that the
# wheels take (LQRController's input_filter). The soil's lateral force lags the steering
# (the transient slip angle) more than the model the gains are designed on knows, and the
# unfiltered loop on a soil slope can fall into a period-2 cycle (docs/controllers.md)
SOIL_STEER_FILTER = 0.5
# conventional steering on soil: LQRController's low_speed. The drive's margin over the
# soil's towing force is small, so a start from rest spends much of a short path below
# 0.8 V_ref, where the gains held there leave a slope's side pull uncorrected
# (docs/controllers.md)
SOIL_LOW_SPEED = 0.3
# slip steering on soil: LQRController's hold_speed (m/s). Below the speed floor the gains
# and steady states are held; held far above the rover's speed they leave a slope's side
# pull uncorrected through a slow start from rest, held far below they take the inner
# wheels' thrust with the strong low-speed differential. Both depend on the rover's speed,
# not the target's, so the floor is capped at this speed (measured over the benchmark's
# slip-steered soil cases, docs/controllers.md)
SOIL_SLIP_HOLD_SPEED = 0.75
# slip steering on soil: LQRController's integral_limit (m s). With the cross-track
# integral held while the differential is at its budget (integral_hold), the buggy's
# traverse of the Martian 15 degree slope at 2.5 m/s settles its integral past 1 m s; any
# limit from 1.25 to 3 followed every feasible slip-steered soil case of the benchmark, the
# larger ones at more error on the slow slope traverses (docs/controllers.md)
SOIL_SLIP_INTEGRAL_LIMIT = 1.25


def zero_order_hold(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(A_d, B_d (n, 1)) of x[k+1] = A_d x[k] + B_d u[k] for dx/dt = A x + B u with u held
    over each period ``dt``: the exact discretisation by the matrix exponential."""

    n = a.shape[0]
    block = np.zeros((n + 1, n + 1))
    block[:n, :n], block[:n, n] = a * dt, b * dt
    phi = expm(block)
    return phi[:n, :n], phi[:n, n:]


def filtered_input(ad: np.ndarray, bd: np.ndarray, share: float) -> tuple[np.ndarray, np.ndarray]:
    """The sampled model (A_d, B_d) with the input passed through the first-order filter
    f[k] = (1 - share) f[k-1] + share u[k] that the plant then takes: the state grows by the
    last filtered input f[k-1], the input is the filter's u[k]."""
    n = ad.shape[0]
    a_aug = np.zeros((n + 1, n + 1))
    a_aug[:n, :n], a_aug[:n, n:], a_aug[n, n] = ad, (1.0 - share) * bd, 1.0 - share
    b_aug = np.vstack([share * bd, [[share]]])
    return a_aug, b_aug


def sampled_model(
    a: np.ndarray, b: np.ndarray, dt: float, input_filter: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """(A_d, B_d) of dx/dt = A x + B u sampled with :func:`zero_order_hold`, with the input
    through :func:`filtered_input` where ``input_filter`` is below 1."""
    ad, bd = zero_order_hold(a, b, dt)
    return filtered_input(ad, bd, input_filter) if input_filter < 1.0 else (ad, bd)


def riccati(ad: np.ndarray, bd: np.ndarray, q, r: float) -> tuple[np.ndarray, np.ndarray]:
    """(P, K (n,)) of the sampled model (A_d, B_d (n, 1)) and the cost sum(x' Q x + r u^2):
    P solves the discrete Riccati equation (:mod:`scipy.linalg`), K = (r + B_d' P B_d)^-1
    B_d' P A_d; Q (a matrix or its diagonal) is padded with zeros to the model's size."""
    q = np.diag(q) if np.ndim(q) == 1 else np.asarray(q)
    q = np.pad(q, ((0, ad.shape[0] - q.shape[0]), (0, ad.shape[0] - q.shape[0])))
    p = solve_discrete_are(ad, bd, q, np.array([[r]]))
    return p, np.linalg.solve(r + bd.T @ p @ bd, bd.T @ p @ ad)[0]


def preview_gains(
    ad: np.ndarray, bd: np.ndarray, ed: np.ndarray, q, r: float, steps: int
) -> np.ndarray:
    """G (steps,) of the LQ-optimal input u[k] = -K x[k] + sum_j G[j] w[k+j] for the sampled
    model x[k+1] = A_d x + B_d u + E_d w[k] with the disturbance w known ``steps`` periods
    ahead and zero after, and the cost of :func:`riccati`. With P and K from
    :func:`riccati` and the closed loop A_c = A_d - B_d K, the cost to go's linear term is
    g[k] = A_c' (P E_d w[k] + g[k+1]), so G[j] = -(r + B_d' P B_d)^-1 B_d' (A_c')^j P E_d
    (discrete optimal preview control)."""
    p, k = riccati(ad, bd, q, r)
    scale = r + float(bd[:, 0] @ p @ bd[:, 0])
    closed_t = (ad - bd @ k[None, :]).T
    out = np.empty(steps)
    g = p @ np.asarray(ed, float).reshape(-1)
    for j in range(steps):
        out[j] = -float(bd[:, 0] @ g) / scale
        g = closed_t @ g
    return out


def discrete_lqr(
    a: np.ndarray, b: np.ndarray, q, r: float, dt: float, input_filter: float = 1.0
) -> np.ndarray:
    """The gain K of u[k] = -K x[k] minimising sum(x' Q x + r u^2) for dx/dt = A x + B u
    sampled by :func:`sampled_model` (:func:`riccati`). With ``input_filter`` below 1 the
    plant takes the input through :func:`filtered_input`, and K has one more element, for
    the last filtered input (unweighted in the cost)."""

    return riccati(*sampled_model(a, b, dt, input_filter), q, r)[1]


class LQRController(SteadyStateFeedforward):
    """Gain-scheduled linear-quadratic regulator with the steady-state feedforward.

    The model is the lateral-yaw equations linearized (eqs. 31-32) with the cross-track
    error e, the heading error and the integral z of e as states; the input is delta_1
    (conventional) or dF_x (slip). Conventional steering is scheduled over speed about
    straight running, slip steering over speed and curvature about each steady turn
    (:func:`rover_gym.analysis.steady_state.linearize`), since the buggy's slip turns are
    open-loop unstable. The gains solve the discrete Riccati equation at the control period
    and are interpolated. The action is

        u = u_ss(k, V) + u_slope - K(V, k) [beta - beta_ss, r - V k, e, e_psi + beta_ss, z]

    with the steady-state input and sideslip of :class:`SteadyStateFeedforward` and the
    straight traverse's input on the observed slope. Why the start from rest, the grip
    budget and the yaw governor are as they are: the design-notes page.

    Args:
        weights: Bryson's-rule deviations (beta rad, r rad/s, e m, e_psi rad, z m s, u in N
            or rad); the defaults were chosen on the benchmark's cases.
        integral_limit: bound of |z| (m s), anti-windup. Default (None):
            :data:`SOIL_SLIP_INTEGRAL_LIMIT` for slip steering on soil, else 1.
        grip_budget: slip: clip the differential to the friction the turn and slope leave,
            sqrt(1 - u_y^2) of mu_x F_z with u_y = |a_y| / (mu_y g cos(slope)).
        low_speed: below ``low_speed`` V_ref hold the gains and steady states there, scale
            the crab angle by the speed ratio and the path feedback by its square root.
            Default: :data:`SOIL_LOW_SPEED` for conventional steering on soil, else 0.8.
        hold_speed: cap (m/s) of that floor, which is then min(low_speed V_ref,
            hold_speed); ``math.inf``: no cap. Default (None): :data:`SOIL_SLIP_HOLD_SPEED`
            for slip steering on soil, else no cap.
        max_yaw_slip: slip on a slope: fade out feedback whose yaw rate would give the
            farthest axle a slip angle l |r - u k| / u past this (rad; 0: no limit).
        input_filter: the share in (0, 1] of each period's new input (delta_1 or dF_x) that
            reaches the rover, f[k] = (1 - share) f[k-1] + share u[k], with the filter in
            the Riccati design (:func:`filtered_input`); 1 passes the input unfiltered.
            Default: :data:`SOIL_STEER_FILTER` for conventional steering on soil, else 1.
        curvature_preview: add the LQ-optimal preview of the path's curvature ahead (the
            observed look-ahead, :meth:`preview_weights`): the turn's change is then met
            before the rover reaches it, as the Riccati design prices it. Default: on for
            slip steering on soil, off otherwise.
        integral_by_distance: grow the cross-track integral by e dt times the share
            min(V / floor, 1) of the speed floor (``low_speed``, ``hold_speed``), the error
            over the distance covered: a stalled rover does not wind it up. Default: on for
            slip steering on soil, off otherwise (e dt).
        integral_hold: slip: hold z while the differential is at its budget (conditional
            integration: the integral does not wind up on errors the saturated input
            cannot correct, and then overshoot when the turn reverses). Default: on for
            slip steering on soil, off otherwise.
    """

    name = "lqr"
    state_size = 3  # speed integral, cross-track integral, the last filtered input

    def __init__(
        self, env, weights=None, integral_limit=None, grip_budget: bool = True,
        low_speed=None, max_yaw_slip: float = 0.1, input_filter=None,
        curvature_preview=None, integral_by_distance=None, hold_speed=None,
        integral_hold=None, **kwargs,
    ):  # fmt: skip
        if input_filter is not None and not (
            isinstance(input_filter, (int, float)) and 0.0 < input_filter <= 1.0
        ):  # before the tables are built
            raise ValueError(f"input_filter must lie in (0, 1], got {input_filter!r}")
        if hold_speed is not None and not (
            isinstance(hold_speed, (int, float)) and hold_speed > 0  # (NaN compares False)
        ):
            raise ValueError(
                f"hold_speed must be a positive speed (m/s), math.inf or None, got {hold_speed!r}"
            )
        for name, flag in (("curvature_preview", curvature_preview),
                           ("integral_by_distance", integral_by_distance),
                           ("integral_hold", integral_hold)):  # fmt: skip
            if flag is not None and not isinstance(flag, (bool, np.bool_)):
                raise ValueError(f"{name} must be True or False, got {flag!r}")
        kwargs.setdefault("feedback", False)
        super().__init__(env, **kwargs)
        if input_filter is None:
            soft = self.contact is not None and self.mode == "conventional"
            input_filter = SOIL_STEER_FILTER if soft else 1.0
        self.input_filter = float(input_filter)
        if curvature_preview is None:
            curvature_preview = self.contact is not None and self.mode == "slip"
        self.curvature_preview = bool(curvature_preview)
        if integral_by_distance is None:
            integral_by_distance = self.contact is not None and self.mode == "slip"
        self.integral_by_distance = bool(integral_by_distance)
        soft_slip = self.contact is not None and self.mode == "slip"
        self.integral_hold = bool(soft_slip if integral_hold is None else integral_hold)
        if integral_limit is None:
            integral_limit = SOIL_SLIP_INTEGRAL_LIMIT if soft_slip else 1.0
        self.grip_budget = bool(grip_budget)
        if not (isinstance(max_yaw_slip, (int, float)) and math.isfinite(max_yaw_slip)
                and max_yaw_slip >= 0):  # fmt: skip
            raise ValueError(
                f"max_yaw_slip must be a non-negative angle (rad), got {max_yaw_slip!r}"
            )
        self.max_yaw_slip = float(max_yaw_slip)
        self._arm = float(np.max(np.abs(self.vehicle.axle_x)))  # the farthest axle (m)
        if low_speed is None:
            soft = self.contact is not None and self.mode == "conventional"
            low_speed = SOIL_LOW_SPEED if soft else 0.8
        if not (isinstance(low_speed, (int, float)) and 0.0 < low_speed <= 1.0):
            raise ValueError(f"low_speed must lie in (0, 1], got {low_speed!r}")
        self.low_speed = float(low_speed)
        if hold_speed is None and self.contact is not None and self.mode == "slip":
            hold_speed = SOIL_SLIP_HOLD_SPEED
        self.hold_speed = math.inf if hold_speed is None else float(hold_speed)
        if weights is None:
            if self.mode == "slip":
                weights = (0.5, 0.5, 0.05, 0.1, 0.2, 0.2 * self.max_differential_force)
            else:
                # on soil the steering angle's deviation shrinks with the square root of the
                # soil's cornering stiffness over the tire's: with the same weight the gains
                # on the soil's soft lateral response put the loop into a period-2 cycle
                # against the tire lag the model leaves out (docs/controllers.md)
                soft = self.model_vehicle.cornering_stiffness / self.vehicle.cornering_stiffness
                weights = (0.05, 0.1, 0.05, 0.05, 0.05, 0.15 * math.sqrt(min(soft, 1.0)))
        weights = tuple(float(w) for w in weights)
        if len(weights) != 6 or not all(math.isfinite(w) and w > 0 for w in weights):
            raise ValueError(f"weights must be 6 positive numbers, got {weights}")
        if not (isinstance(integral_limit, (int, float)) and math.isfinite(integral_limit)
                and integral_limit > 0):  # fmt: skip
            raise ValueError(f"integral_limit must be positive, got {integral_limit!r}")
        self.weights = weights
        self.integral_limit = float(integral_limit)
        inverse = 1.0 / np.square(weights)
        self._q, self._r = inverse[:5], float(inverse[5])
        # (speeds, curvatures, 5 or 6): the gains are even in the curvature (mirror symmetry)
        n_k = len(self.curvatures) if self.mode == "slip" else 1
        self.gain_table = np.array([
            [self.gain(speed, self._table_point(i, j)) for j in range(n_k)]
            for i, speed in enumerate(self.speeds)
        ])  # fmt: skip
        # (speeds, curvatures, look-ahead points): the preview's weights on the observed
        # curvatures, even in the curvature like the gains
        self.preview_table = None
        if self.curvature_preview:
            self.preview_table = np.array([
                [self.preview_weights(speed, i, j) for j in range(n_k)]
                for i, speed in enumerate(self.speeds)
            ])  # fmt: skip

    def _table_point(self, i: int, j: int):
        """The steady state of the table at speed i, curvature j (the nearest solved one
        below it where the turn has none), or None for straight running."""
        if self.mode != "slip":
            return None
        row = self.slip_states[i][: j + 1]
        return next((res for res in reversed(row) if res is not None), None)

    def model(self, speed: float, turn=None) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) of the tracking model at ``speed``: about straight running
        (:meth:`LinearModel.tracking_matrices`), or about the slip-steering steady state
        ``turn`` (its :func:`~rover_gym.analysis.steady_state.linearize`, in beta = v/V)."""
        a, b = self._model(speed).tracking_matrices(self.mode)
        if turn is not None:
            a_vr, b_vr = steady_state.linearize(turn, self.vehicle)
            v = turn.speed
            a[:2, :2] = [[a_vr[0, 0], a_vr[0, 1] / v], [a_vr[1, 0] * v, a_vr[1, 1]]]
            b[:2] = b_vr[0] / v, b_vr[1]
        return a, b

    def gain(self, speed: float, turn=None) -> np.ndarray:
        """K (5,) of the Riccati solution for :meth:`model` at ``speed`` (and ``turn``);
        (6,) with the filtered input's element where ``input_filter`` is below 1."""
        a, b = self.model(speed, turn)
        return discrete_lqr(a, b, self._q, self._r, self.params.control_dt, self.input_filter)

    def curvature_disturbance(self, i: int, j: int) -> np.ndarray:
        """E of the tracking states' response to the rate of change of the path's curvature
        w = dk/dt at table speed i and curvature j: dx/dt = A x + B u + E w. The states are
        departures from the steady state of the current curvature, so a changing k moves
        them: r - V k by -V, beta - beta_ss and e_psi + beta_ss by -/+ dbeta_ss/dk; the
        filtered input's departure (``input_filter`` below 1) moves by -du_ss/dk, per
        period's change of k (:meth:`preview_weights` applies it so)."""
        speed = self.speeds[i]
        k = self.curvatures
        dbeta = np.gradient(self.beta_table[i], k)[j]
        e = np.array([-dbeta, -speed, 0.0, dbeta, 0.0])
        if self.input_filter < 1.0:
            e = np.append(e, -np.gradient(self.table[i], k)[j])
        return e

    def preview_weights(self, speed: float, i: int, j: int) -> np.ndarray:
        """H (look-ahead points,) of the preview input H . k_obs at table speed i and
        curvature j: :func:`preview_gains` of the sampled model with the curvature's change
        per period as the disturbance (:meth:`curvature_disturbance`), taken over the
        periods the rover needs at ``speed`` to reach the farthest look-ahead point, with the
        curvature between the observed points interpolated linearly as the observation's
        look-ahead gives it (and held beyond the last)."""
        dt = self.params.control_dt
        a, b = self.model(speed, self._table_point(i, j))
        e = self.curvature_disturbance(i, j)
        n = a.shape[0]
        ad, bd = sampled_model(a, b, dt, self.input_filter)
        ed = np.zeros(ad.shape[0])
        ed[:n] = zero_order_hold(a, e[:n], dt)[1][:, 0] / dt  # k's change spread over dt
        ed[n:] = e[n:]
        ahead = np.asarray(self.cfg.lookahead, float)
        steps = int(math.ceil(ahead[-1] / (speed * dt)))
        g = preview_gains(ad, bd, ed, self._q, self._r, steps)
        s = np.arange(steps + 1) * speed * dt
        hats = np.array([np.interp(s, ahead, row) for row in np.eye(len(ahead))])
        return np.diff(hats, axis=1) @ g

    def _gain_at(self, speed: float, curvature: float = 0.0, table=None) -> np.ndarray:
        """The scheduled gain (or ``table``'s row), bilinear in speed and |curvature| over
        the table."""
        v = float(np.clip(speed, self.speeds[0], self.speeds[-1]))
        table = self.gain_table if table is None else table
        n = table.shape[2]
        if table.shape[1] > 1:
            k = min(abs(curvature), self.curvatures[-1])
            by_speed = np.array([[np.interp(k, self.curvatures, table[i, :, c]) for c in
                                  range(n)] for i in range(len(self.speeds))])  # fmt: skip
        else:
            by_speed = table[:, 0]
        return np.array([np.interp(v, self.speeds, by_speed[:, c]) for c in range(n)])

    def closed_loop_eigenvalues(
        self, a: np.ndarray, b: np.ndarray, speed: float, curvature: float = 0.0
    ) -> np.ndarray:
        """Continuous-time equivalents log(z)/dt (1/s) of the eigenvalues z of the sampled
        loop x[k+1] = (A_d - B_d K) x[k] for a model (A, B) of the tracking states and the
        gain scheduled at ``speed`` and ``curvature``: all real parts negative when the loop
        is stable (with the input filter's state where ``input_filter`` is below 1)."""
        ad, bd = sampled_model(a, b, self.params.control_dt, self.input_filter)
        closed = ad - bd @ self._gain_at(speed, curvature)[None, :]
        return np.log(np.linalg.eigvals(closed).astype(complex)) / self.params.control_dt

    def _grip(self, d, speed: float, kappa: float) -> float:
        """The share of mu_x F_z the drive and differential may take (see ``grip_budget``)."""
        if not self.grip_budget:
            return 1.0
        g = self.vehicle.gravity
        cos_slope = math.sqrt(max(1.0 - d["sin_slope"] ** 2, 0.0))
        lateral = abs(speed * speed * kappa - d["gravity_body"][1])
        use = min(lateral / (self.model_vehicle.mu_y_max * g * max(cos_slope, 1e-3)), 1.0)
        return max(math.sqrt(1.0 - use * use), 0.2)

    def speed_floor(self, target_speed: float) -> float:
        """The speed below which the gains and steady states are held (the start from rest):
        ``low_speed`` times the target speed, at most ``hold_speed``."""
        return min(self.low_speed * target_speed, self.hold_speed)

    def scheduled_speed(self, speed: float, target_speed: float) -> float:
        """The speed the gains and steady states are taken at: the rover's, but at least
        :meth:`speed_floor` and 0.05 m/s."""
        return max(speed, self.speed_floor(target_speed), 0.05)

    def _yaw_governor(self, d, kappa: float, feedback: float) -> float:
        """The feedback, faded out where it drives the yaw rate's departure from the path's
        past u max_yaw_slip / l on a slope (slip steering; see ``max_yaw_slip``)."""
        if self.mode != "slip" or self.max_yaw_slip <= 0 or d["sin_slope"] < 1e-3:
            return feedback
        u = max(d["u"], 0.0)
        departure = d["r"] - u * kappa
        limit = u * self.max_yaw_slip / self._arm
        over = abs(departure) - limit
        if over > 0 and feedback * departure > 0:
            feedback *= max(0.0, 1.0 - over / max(limit, 1e-6))
        return feedback

    def _act(self, d, state):
        # a start from rest (see low_speed): the gains of the speed floor, the crab angle
        # scaled by V over the floor, the path errors by its square root
        floor = self.speed_floor(d["target_speed"])
        speed = self.scheduled_speed(d["speed"], d["target_speed"])
        ramp = min(max(d["speed"], 0.0) / floor, 1.0) if floor > 0 else 1.0
        kappa = self._preview_curvature(d, self.preview)
        command = self._lookup(kappa, speed) + self._slope_term(d)
        beta_ss = self._lookup(kappa, speed, self.beta_table)
        beta_ss += self._slope_term(d, self.slope_beta)
        beta_ss *= ramp
        beta = math.atan2(d["v"], max(abs(d["u"]), floor, 1e-6))
        e = d["cross_track"]
        z = state[1]
        x = np.array([beta - beta_ss, d["r"] - speed * kappa, e, d["heading_error"] + beta_ss, z])
        x[2:] *= math.sqrt(ramp)
        if self.input_filter < 1.0:  # the last filtered input's departure from this one's
            x = np.append(x, state[2] - command)
        command += self._yaw_governor(d, kappa, -float(self._gain_at(speed, kappa) @ x))
        if self.preview_table is not None:
            command += float(self._gain_at(speed, kappa, self.preview_table) @ d["kappa"])
        if self.input_filter < 1.0:
            command = (1.0 - self.input_filter) * state[2] + self.input_filter * command
            state[2] = command
        grow = e * self.params.control_dt * (ramp if self.integral_by_distance else 1.0)
        slip = self.mode == "slip"
        budget = self._grip(d, speed, kappa) if slip else 1.0
        limit = self._differential_budget(budget) * self.max_differential_force
        if slip and self.integral_hold and abs(command) >= limit:
            grow = 0.0  # the differential _slip_action gives is at its budget: hold z
        state[1] = float(np.clip(z + grow, -self.integral_limit, self.integral_limit))
        if slip:
            return self._slip_action(d, state, command, budget)
        return np.concatenate([[self._drive(d, state)], self._steer_action(command)])
