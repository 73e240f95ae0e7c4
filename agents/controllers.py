"""Reference controllers for the rover environments, with the SB3 policy interface.

Every controller has ``predict(obs, state=None, episode_start=None, deterministic=True)``
returning ``(actions, state)`` like an SB3 policy, so SB3's ``evaluate_policy`` and the
benchmark treat controllers and trained agents alike. They read only the env's documented
observation (see the env docstring) plus what they are given at construction: the env's
configuration (target speed, scales) and the vehicle parameters. They never read the
simulator state (but for the privileged ``mppi``).

The first three turn the path into a commanded path curvature and map it to an action with
their own model of the rover; the others close loops on the path errors and the rover's
state directly:

- :class:`KinematicAckermann`: pure pursuit on the look-ahead geometry, steering from the
  minimum-radius kinematic law (eq. 34). Trusts the kinematic model, ignores slip.
- :class:`LinearFeedforward`: the steering angle (eq. 39) or differential force (eq. 49)
  that the linearized model gives for the commanded curvature at the current speed, with
  optional feedback on the cross-track and course errors (``feedback=False``: the pure
  feedforward of the paper's analysis).
- :class:`SteadyStateFeedforward`: the same with the nonlinear steady states of
  :mod:`rover_gym.analysis.steady_state`, tabulated over curvature and speed at construction, plus
  the slope compensation of eq. 52 (slip) or its steered-wheel analogue.
- :class:`PIDController`: PID on cross-track error plus heading, no model.
- :class:`LQRController`: a gain-scheduled linear-quadratic regulator on the linearized
  lateral-yaw model with the path errors and an integral, plus the steady-state feedforward.
- :class:`MPPIController`: model predictive path integral control on the env's own compiled
  step from the simulator's full state: *privileged* (:attr:`Controller.privileged`), the
  model-predictive bound of the benchmark, not one of the fair competitors.

A speed loop (PI on the speed error, with rolling-resistance and slope feedforward) sets the
drive action of all of them but ``mppi``. Controller state (the loop integrators) is carried
per env in the returned ``state`` array and also kept internally, so
``action, _ = c.predict(obs)`` in a loop works too; ``episode_start`` (or :meth:`reset`)
clears it.
"""

from __future__ import annotations

import math

import numpy as np

from rover_gym import tasks
from rover_gym.analysis import steady_state
from rover_gym.envs.layout import ObsSource
from rover_gym.physics import linear, steering
from rover_gym.physics.steering import STEERINGS

__all__ = [
    "Controller",
    "KinematicAckermann",
    "LinearFeedforward",
    "SteadyStateFeedforward",
    "PIDController",
    "LQRController",
    "MPPIController",
    "PureLinearFeedforward",
    "CONTROLLERS",
    "make_controller",
    "controllers_for",
]


class Controller:
    """Base class: observation decoding, the speed loop and the SB3-style ``predict``.

    Args:
        env: the env (wrapped or not) whose configuration and vehicle the controller uses.
        speed_gains: (kp, ki) of the speed loop, in action units per relative speed error.
    """

    name = "controller"
    # the speed loop integrates only while the relative speed error is below this: from
    # rest the error stays near 1 for seconds and the integral, wound up on it, overshot
    # the target speed by up to 30% (the lunar buggy on the 5 m circle at 1.71 m/s: 2.24
    # m/s, 0.11 m RMS for lqr; with the band 0.02 m)
    speed_integral_band = 0.2
    modes: tuple[str, ...] = STEERINGS
    turns_on_the_spot = False  # drives the point_turn task (True) or follows paths (False)
    privileged = False  # reads only the observation (True: the simulator's full state)
    state_size = 2  # speed integral, cross-track integral

    def __init__(self, env, speed_gains=(0.5, 0.3)):
        base = env.unwrapped
        cfg = base.cfg
        if cfg.steering not in self.modes:
            raise ValueError(f"{type(self).__name__} does not drive {cfg.steering} steering")
        turn = cfg.task == tasks.POINT_TURN
        if turn != self.turns_on_the_spot:
            raise ValueError(
                f"{self.name} turns on the spot: it needs the point_turn task"
                if self.turns_on_the_spot
                else f"{self.name} follows paths: the point_turn task needs 'breakaway_turn'"
            )
        self.cfg = cfg
        self.vehicle = cfg.vehicle
        self.mode = cfg.steering
        self.steer_mode = cfg.steer_mode
        self.max_drive_force = base.max_drive_force
        self.max_differential_force = base.max_differential_force
        self.max_steer_angle = base.max_steer_angle
        self.kp_speed, self.ki_speed = speed_gains
        # the observation decoded by name through the env's layout (units of each element)
        self._layout = base.observation_layout
        self._action_size = base.action_layout.size
        self._at = {
            name: self._layout.index(name)
            for name in ("u", "v", "r", "cross_track", "heading_error", "speed_error",
                         "gravity_x", "gravity_y")
        }  # fmt: skip
        self._kappa = self._layout.indices(ObsSource.CURVATURE)
        self._memory = None

    # ------------------------------------------------------------------ interface

    def reset(self) -> None:
        """Forget the internal integrator state."""
        self._memory = None

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        """Actions for observations of shape (obs_dim,) or (N, obs_dim)."""
        obs = np.asarray(obs, dtype=np.float64)
        single = obs.ndim == 1
        obs2 = obs[None] if single else obs
        n = obs2.shape[0]
        if state is None:
            state = self._memory if self._memory is not None and len(self._memory) == n else None
        state = np.zeros((n, self.state_size)) if state is None else np.array(state, dtype=float)
        state = state.reshape(n, self.state_size)
        if episode_start is not None:
            state[np.asarray(episode_start, dtype=bool).reshape(n)] = 0.0
        action = np.empty((n, self._action_dim()))
        for i in range(n):
            action[i] = self._act(self._decode(obs2[i]), state[i])
        action = np.clip(action, -1.0, 1.0).astype(np.float32)
        self._memory = state
        return (action[0], state[0].copy()) if single else (action, state.copy())

    def __call__(self, obs):
        return self.predict(obs)[0]

    def _action_dim(self) -> int:
        return self._action_size

    # ------------------------------------------------------------------ observation

    def _decode(self, o: np.ndarray) -> dict:
        """The observation's physical values (the layout's units) and what follows from
        them; the episode's target speed is read from the observation when it holds it."""
        at = self._at
        values = self._layout.decode(o, self.cfg.target_speed)
        v_ref = float(self._layout.decode_target_speed(o, self.cfg.target_speed))
        g = self.vehicle.gravity
        gx, gy = values[at["gravity_x"]], values[at["gravity_y"]]  # -sin(slope) sin/cos(psi)
        u, v = values[at["u"]], values[at["v"]]
        heading = values[at["heading_error"]]
        return {
            "target_speed": v_ref,
            "u": u,
            "v": v,
            "r": values[at["r"]],
            "speed": v_ref + values[at["speed_error"]],
            "cross_track": values[at["cross_track"]],
            "heading_error": heading,
            "course_error": heading + math.atan2(v, max(abs(u), 1e-6)),
            "kappa": values[self._kappa],
            "gravity_body": (gx * g, gy * g),  # m/s^2 along body x, y
            "sin_slope": math.hypot(gx, gy),
            "slope_heading": math.atan2(-gx, -gy),  # psi measured in the slope frame
        }

    def _preview_curvature(self, d: dict, distance: float) -> float:
        return float(np.interp(distance, self.cfg.lookahead, d["kappa"]))

    # ------------------------------------------------------------------ speed loop

    def _drive(self, d: dict, state: np.ndarray, headroom: float = 1.0) -> float:
        """Drive action: PI on the speed error plus feedforward of rolling and slope forces.

        ``headroom`` bounds the drive action (slip steering leaves 1 - |differential| so the
        steering keeps its authority on every wheel); the integrator stops while the drive is
        at that bound and while the relative speed error exceeds
        :attr:`speed_integral_band` (anti-windup: a start from rest).
        """
        cfg, veh = self.cfg, self.vehicle
        error = (d["target_speed"] - d["speed"]) / d["target_speed"]
        per_wheel = cfg.rolling_resistance * veh.weight / veh.n_wheels
        per_wheel -= veh.mass * d["gravity_body"][0] / veh.n_wheels  # climb the slope's pull
        if self.mode == "slip":
            per_wheel -= veh.mass * d["v"] * d["r"] / veh.n_wheels  # eq. 48
        ff = per_wheel / self.max_drive_force
        drive = ff + self.kp_speed * error + self.ki_speed * state[0]
        limit = max(headroom, 0.05)
        if (abs(drive) < limit or drive * error < 0) and abs(error) < self.speed_integral_band:
            state[0] = float(np.clip(state[0] + error * cfg.control_dt, -5.0, 5.0))
        return float(np.clip(drive, -limit, limit))

    def _slip_action(self, d: dict, state: np.ndarray, dfx: float, budget: float = 1.0):
        """[drive, differential] with the differential first, within ``budget`` (a share of
        the action range): the drive gets what is left."""
        differential = float(np.clip(dfx / self.max_differential_force, -budget, budget))
        return np.array([self._drive(d, state, budget - abs(differential)), differential])

    # ------------------------------------------------------------------ curvature to action

    def _steer_action(self, delta: float) -> np.ndarray:
        """Conventional steering actions for the front control angle delta_1 (rad)."""
        a = delta / self.max_steer_angle
        if self.steer_mode == "two_angle":
            return np.array([a, -a])
        return np.array([a])

    def _feedback_curvature(self, d: dict, k_e: float, k_chi: float) -> float:
        """Path-following correction (1/m): e'' + V k_chi e' + V^2 k_e e = 0 in arc length."""
        return -k_e * d["cross_track"] - k_chi * math.sin(d["course_error"])

    def _act(self, d: dict, state: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError


kinematic_steer_angle = steering.kinematic_control_angle  # the kinematic law (eqs. 34, 19)


def _steer_gains(vehicle, steer_mode: str) -> np.ndarray:
    if steer_mode == "front":
        gains = np.zeros(vehicle.n_axles)
        gains[0] = 1.0
        return gains
    return steering.linear_steer_gains(vehicle)


class KinematicAckermann(Controller):
    """Pure pursuit with the kinematic steering law (conventional steering only).

    The commanded curvature is that of the arc from G through the path point ``lookahead``
    metres ahead (pure pursuit, k = 2 y / L^2 in the body frame), turned into steering angles
    by the minimum-radius kinematic law (eq. 34). No slip, no slope: by design.

    Args:
        lookahead: (minimum m, seconds at the current speed) of the look-ahead distance.
    """

    name = "kinematic_ackermann"
    modes = ("conventional",)

    def __init__(self, env, lookahead=(1.0, 1.2), **kwargs):
        super().__init__(env, **kwargs)
        self.lookahead = lookahead

    def _target_point(self, d: dict, distance: float):
        """Path point ``distance`` ahead of the closest point, in the body frame of G."""
        s = np.linspace(0.0, distance, 33)
        kappa = np.interp(s, self.cfg.lookahead, d["kappa"])
        heading = np.concatenate([[0.0], np.cumsum(0.5 * (kappa[1:] + kappa[:-1]) * np.diff(s))])
        mid = 0.5 * (heading[1:] + heading[:-1])
        x = np.sum(np.cos(mid) * np.diff(s))
        y = np.sum(np.sin(mid) * np.diff(s))
        dx, dy = x, y - d["cross_track"]  # from G, in the path frame
        c, s_ = math.cos(d["heading_error"]), math.sin(d["heading_error"])
        return dx * c + dy * s_, -dx * s_ + dy * c

    def _act(self, d, state):
        distance = max(self.lookahead[0], self.lookahead[1] * d["speed"])
        xb, yb = self._target_point(d, distance)
        curvature = 2.0 * yb / max(xb * xb + yb * yb, 1e-6)
        delta = kinematic_steer_angle(self.vehicle, curvature, self.steer_mode)
        return np.concatenate([[self._drive(d, state)], self._steer_action(delta)])


class LinearFeedforward(Controller):
    """Linearized-model feedforward (eqs. 39, 49) with optional path feedback.

    Args:
        feedback: add the cross-track/course correction to the path curvature (default);
            ``False`` is the pure feedforward the paper analyses.
        gains: (k_e 1/m^2, k_chi 1/m) of the correction: a critically damped response with
            a spatial frequency of 0.5 1/m by default.
        preview: distance ahead (m) at which the path curvature is read.
    """

    name = "linear_feedforward"

    def __init__(
        self, env, feedback: bool = True, gains=(0.25, 1.0), preview: float = 0.0, **kwargs
    ):
        super().__init__(env, **kwargs)
        self.feedback = feedback
        self.gains = gains
        self.preview = preview
        self._steer_k = _steer_gains(self.vehicle, self.steer_mode)
        self._models: dict[float, linear.LinearModel] = {}

    def _model(self, speed: float) -> linear.LinearModel:
        key = round(max(speed, 0.05), 3)
        if key not in self._models:
            self._models[key] = linear.linear_model(self.vehicle, key, steer_gains=self._steer_k)
        return self._models[key]

    def _curvature(self, d) -> float:
        curvature = self._preview_curvature(d, self.preview)
        if self.feedback:
            curvature += self._feedback_curvature(d, *self.gains)
        return curvature

    def _act(self, d, state):
        curvature = self._curvature(d)
        model = self._model(d["speed"])
        if self.mode == "slip":
            dfx = curvature / (sum(self.vehicle.track) * model.slip_curvature_gain)  # eq. 49
            return self._slip_action(d, state, dfx)
        delta = curvature / model.curvature_gain  # eq. 39
        return np.concatenate([[self._drive(d, state)], self._steer_action(delta)])


class SteadyStateFeedforward(LinearFeedforward):
    """Nonlinear steady-state feedforward, tabulated at construction, with slope compensation.

    Slip steering: dF_x(curvature, speed) from
    :func:`~rover_gym.analysis.steady_state.slip_steady_state` plus the closed-form slope term
    of eq. 52 (:func:`~rover_gym.analysis.steady_state.slip_slope_straight`). Conventional:
    the control angle delta_1 whose dynamic steady state
    (:func:`~rover_gym.analysis.steady_state.dynamic_steady_state`) has the commanded
    curvature, plus the angle that keeps a straight traverse straight on the slope (r = 0).

    Args:
        speeds: speeds (m/s) of the table; default up to 2.5 times the target speed.
        radii: radii (m) of the table; curvatures between are interpolated.
    """

    name = "steady_state_feedforward"

    def __init__(
        self,
        env,
        speeds=None,
        radii=(2.0, 3.0, 5.0, 8.0, 12.0, 20.0, 35.0, 60.0, 150.0, 1000.0),
        **kwargs,
    ):
        super().__init__(env, **kwargs)
        top = 2.5 * max((self.cfg.target_speed, *(self.cfg.target_speed_range or ())))
        self.speeds = np.asarray(speeds if speeds is not None else np.linspace(0.1, top, 10), float)
        self.radii = np.asarray(sorted(radii), float)
        self._build_tables()

    def _build_tables(self):
        veh = self.vehicle
        n_v = len(self.speeds)
        # curvature axis (positive half; the rover is symmetric left/right)
        if self.mode == "slip":
            self.curvatures = np.concatenate([[0.0], 1.0 / self.radii[::-1]])
            table = np.zeros((n_v, len(self.curvatures)))
            beta = np.zeros_like(table)
            self.slip_states = [[None] * len(self.curvatures) for _ in self.speeds]
            for i, speed in enumerate(self.speeds):
                last = (0.0, 0.0)
                for j, k in enumerate(self.curvatures[1:], start=1):
                    res = steady_state.slip_steady_state(veh, 1.0 / k, speed)
                    last = (res.dfx, res.beta) if res.converged else last  # beyond: saturate
                    table[i, j], beta[i, j] = last
                    self.slip_states[i][j] = res if res.converged else None
            self.beta_table = beta
            # keep the branch where more dF_x gives more curvature (the stable one, d(1/R)/d(dF_x)
            # > 0); past the peak of dF_x the steady states of a sharp turn are unstable
            self.table = np.maximum.accumulate(table, axis=1)
            slopes = np.radians(np.linspace(0.0, 25.0, 11))
            self.slope_grid = slopes
            straight = [steady_state.slip_slope_straight(veh, a) for a in slopes[1:]]
            self.slope_dfx = np.array([0.0] + [res.dfx or 0.0 for res in straight])
            self.slope_beta = np.array(
                [0.0] + [res.beta if res.converged else 0.0 for res in straight]
            )
        else:
            # delta_1 for each achievable steady curvature, per speed
            deltas = np.array([float(steering.min_radius_angle(veh, r)) for r in self.radii[::-1]])
            if self.steer_mode == "front":
                deltas = np.array(
                    [kinematic_steer_angle(veh, 1.0 / r, "front") for r in self.radii[::-1]]
                )
            self.curvatures = np.concatenate([[0.0], 1.0 / self.radii[::-1]])
            table = np.zeros((n_v, len(self.curvatures)))
            beta = np.zeros_like(table)
            for i, speed in enumerate(self.speeds):
                got_k, got_d, got_b = [0.0], [0.0], [0.0]
                for delta in deltas:
                    steer = self._wheel_angles(delta)
                    res = steady_state.dynamic_steady_state(veh, None, speed, steer=steer)
                    if res.converged and res.r > got_k[-1] * speed:
                        got_k.append(res.r / speed)
                        got_d.append(delta)
                        got_b.append(res.beta)
                table[i] = np.interp(self.curvatures, got_k, got_d, right=got_d[-1])
                beta[i] = np.interp(self.curvatures, got_k, got_b, right=got_b[-1])
                # beyond the last reachable curvature extrapolate with the kinematic slope
                beyond = self.curvatures > got_k[-1]
                table[i, beyond] = got_d[-1] + (self.curvatures[beyond] - got_k[-1]) * (
                    got_d[-1] / max(got_k[-1], 1e-9)
                )
            self.table = table
            self.beta_table = beta
            self.slope_grid = np.radians(np.linspace(0.0, 25.0, 11))
            solved = [self._slope_delta(a) for a in self.slope_grid]
            self.slope_delta = np.array([delta for delta, _ in solved])
            self.slope_beta = np.nan_to_num(np.array([b for _, b in solved]))

    def _wheel_angles(self, delta: float) -> np.ndarray:
        return steering.control_steer(self.vehicle, delta, self.steer_mode)

    def _slope_delta(self, slope: float) -> tuple[float, float]:
        """Control angle that gives r = 0 across ``slope`` at the target speed (heading 0;
        the middle of ``target_speed_range`` when the env draws one per episode), and the
        sideslip angle beta of that steady state (NaN, NaN where there is none)."""
        if slope == 0.0:
            return 0.0, 0.0
        from scipy.optimize import brentq

        speed = self.cfg.target_speed
        if self.cfg.target_speed_range is not None:
            speed = 0.5 * sum(self.cfg.target_speed_range)

        def solve(delta):
            return steady_state.dynamic_steady_state(
                self.vehicle, None, speed, slope=slope, steer=self._wheel_angles(delta)
            )

        def yaw_rate(delta):
            res = solve(delta)
            return res.r if res.converged else math.nan

        lo, hi = -0.3, 0.3
        f_lo, f_hi = yaw_rate(lo), yaw_rate(hi)
        if not (math.isfinite(f_lo) and math.isfinite(f_hi)) or f_lo * f_hi > 0:
            return math.nan, math.nan
        delta = brentq(yaw_rate, lo, hi, xtol=1e-8)
        return delta, solve(delta).beta

    def _lookup(self, curvature: float, speed: float, table=None) -> float:
        """The tabulated steady-state input (or ``table``'s quantity, odd in the curvature)
        at ``curvature`` and ``speed``, interpolated bilinearly."""
        table = self.table if table is None else table
        sign = math.copysign(1.0, curvature)
        k = min(abs(curvature), self.curvatures[-1])
        v = float(np.clip(speed, self.speeds[0], self.speeds[-1]))
        row = np.array([np.interp(k, self.curvatures, table[i]) for i in range(len(self.speeds))])
        return sign * float(np.interp(v, self.speeds, row))

    def _slope_term(self, d, table=None) -> float:
        """The straight traverse's input (or ``table``'s quantity) on the observed slope."""
        slope = math.asin(min(d["sin_slope"], 0.999))
        if slope == 0.0:
            return 0.0
        if table is None:
            table = self.slope_dfx if self.mode == "slip" else np.nan_to_num(self.slope_delta)
        # eq. 52: the side force scales with cos(psi) of the heading in the slope frame
        return float(np.interp(slope, self.slope_grid, table)) * math.cos(d["slope_heading"])

    def _act(self, d, state):
        curvature = self._curvature(d)
        command = self._lookup(curvature, d["speed"]) + self._slope_term(d)
        if self.mode == "slip":
            return self._slip_action(d, state, command)
        return np.concatenate([[self._drive(d, state)], self._steer_action(command)])


class PIDController(Controller):
    """The plain baseline: PID on the cross-track error plus a heading term, no model.

    steer (or differential) action = -(kp e + ki integral(e) + kd de/dt) - kh heading_error,
    with de/dt = V sin(course error) from the observation.
    """

    name = "pid"

    def __init__(self, env, gains=None, **kwargs):
        super().__init__(env, **kwargs)
        if gains is None:  # set by hand, checked on the 20 m circle and random paths at 1 m/s
            gains = (0.6, 0.05, 0.8, 1.2) if self.mode == "slip" else (0.5, 0.05, 0.8, 1.5)
        self.kp, self.ki, self.kd, self.kh = gains

    def _act(self, d, state):
        e = d["cross_track"]
        state[1] = float(np.clip(state[1] + e * self.cfg.control_dt, -10.0, 10.0))
        e_rate = d["speed"] * math.sin(d["course_error"])
        command = (
            -(self.kp * e + self.ki * state[1] + self.kd * e_rate) - self.kh * d["heading_error"]
        )
        if self.mode == "slip":
            return self._slip_action(d, state, command * self.max_differential_force)
        steer = self._steer_action(command * self.max_steer_angle)
        return np.concatenate([[self._drive(d, state)], steer])


def zero_order_hold(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(A_d, B_d (n, 1)) of x[k+1] = A_d x[k] + B_d u[k] for dx/dt = A x + B u with u held
    over each period ``dt``: the exact discretisation by the matrix exponential."""
    from scipy.linalg import expm

    n = a.shape[0]
    block = np.zeros((n + 1, n + 1))
    block[:n, :n], block[:n, n] = a * dt, b * dt
    phi = expm(block)
    return phi[:n, :n], phi[:n, n:]


def discrete_lqr(a: np.ndarray, b: np.ndarray, q, r: float, dt: float) -> np.ndarray:
    """The gain K of u[k] = -K x[k] minimising sum(x' Q x + r u^2) for dx/dt = A x + B u
    sampled with :func:`zero_order_hold` (the discrete Riccati equation of
    :mod:`scipy.linalg`)."""
    from scipy.linalg import solve_discrete_are

    ad, bd = zero_order_hold(a, b, dt)
    q = np.diag(q) if np.ndim(q) == 1 else np.asarray(q)
    p = solve_discrete_are(ad, bd, q, np.array([[r]]))
    return np.linalg.solve(r + bd.T @ p @ bd, bd.T @ p @ ad)[0]


class LQRController(SteadyStateFeedforward):
    """Gain-scheduled linear-quadratic regulator with the steady-state feedforward.

    The model: the lateral-yaw equations linearized (eqs. 31-32,
    :meth:`rover_gym.physics.linear.LinearModel.tracking_matrices`) with the cross-track error e,
    the heading error and the integral of e as states; the input is the control angle
    delta_1 (conventional) or dF_x (slip, M_ze = dF_x sum(t_i)). Conventional steering is
    scheduled over speed on the model about straight running. Slip steering is scheduled
    over speed and curvature: about a steady turn its lateral-yaw block is the turn's own
    linearization (:func:`rover_gym.analysis.steady_state.linearize`), which differs from straight
    running by much (the lunar buggy's slip turns are open-loop unstable with dF_x held).
    The gains come from the discrete Riccati equation at the control period (zero-order
    hold) at every point of the table, and are interpolated. The action is

        u = u_ss(k, V) + u_slope - K(V, k) [beta - beta_ss, r - V k, e, e_psi + beta_ss, z]

    with the nonlinear steady-state input u_ss and sideslip beta_ss of the path's
    curvature k (the tables of :class:`SteadyStateFeedforward`) and the straight
    traverse's input on the observed slope (eq. 52 or its steered analogue); the integral
    z takes up what the feedforward misses (a slope's steady yaw moment, model errors).

    Args:
        weights: (beta rad, r rad/s, e m, e_psi rad, z m s, u) of Bryson's rule: the
            deviation of each that costs as much as the others; u in N (slip) or rad.
            Default, chosen on the benchmark's traverses, circles and random paths (both
            presets, 0.2-2.5 m/s): slip (0.5, 0.5, 0.05, 0.1, 0.2, 0.2 max dF_x): dF_x
            kept small, as every newton of it costs lateral grip on the friction ellipse;
            conventional (0.05, 0.1, 0.05, 0.05, 0.05, 0.15 rad).
        integral_limit: bound of |z| (m s), anti-windup.
        grip_budget: slip steering: keep the lateral grip the path needs. The lateral
            acceleration the tires must give, a_y = V^2 k - g_y (turn and slope, g_y the
            observed gravity along body y), takes u_y = |a_y| / (mu_y g cos(slope)) of each
            wheel's friction ellipse, which leaves sqrt(1 - u_y^2) of mu_x F_z for the
            drive and the differential together: the differential is clipped to it and the
            speed loop gets what remains (without it a start across a slope, drive and
            differential at the friction limit, slides down the slope).
        low_speed: the start from rest, as a share of the target speed V_ref. Below
            low_speed V_ref the gains and the steady states are those of low_speed V_ref
            (the path-error gains grow as 1/V toward rest, where the rover cannot use
            them); the steady crab angle is scaled by ramp = V / (low_speed V_ref) and the
            feedback of the path errors and their integral by sqrt(ramp): at rest the
            rover has no sideslip to correct and no speed to correct the path with, so it
            gets up to speed first (a slip-steered start across a slope that spends the
            grip on the differential at rest slides down the slope), while the square
            root lets the path errors back in early enough for a long acceleration (to
            2.5 m/s the buggy accelerates over most of a 20 m traverse). The buggy's slip
            traverses (``python -m benchmarks.steering --scenarios
            traverse_10deg,traverse_15deg --vehicles lrv``) chose the design: without the
            scaling the one at 1 m/s followed its path several times less closely, and
            the fast ones followed it more closely with the feedback scaled by sqrt(ramp)
            than by ramp.
        max_yaw_slip: slip steering on a slope: the largest slip angle (rad) a yaw rate
            away from the path's may give the wheels, l |r - u k| / u with l the farthest
            axle's distance from the centre of mass; the feedback that drives the yaw past
            it is faded out, linearly to nothing at twice it (0: no limit). On a slope the
            tires' lateral grip holds the rover against gravity; a skid-turn spends it, and
            at low speed, where a small yaw rate is a large slip angle, the heading
            feedback skid-turned the rover: the buggy's 15 degree traverse at 0.2 m/s
            started with the whole differential and slid down the slope, where the limit
            holds it as closely as conventional steering's best. Off on flat ground,
            where a skid-turn costs no hold and the slalom and random paths need the fast
            yaw (with a limit there the buggy's slalom followed its path several times
            less closely).
    """

    name = "lqr"

    def __init__(
        self, env, weights=None, integral_limit: float = 1.0, grip_budget: bool = True,
        low_speed: float = 0.8, max_yaw_slip: float = 0.1, **kwargs,
    ):  # fmt: skip
        kwargs.setdefault("feedback", False)
        super().__init__(env, **kwargs)
        self.grip_budget = bool(grip_budget)
        if not (isinstance(max_yaw_slip, (int, float)) and math.isfinite(max_yaw_slip)
                and max_yaw_slip >= 0):  # fmt: skip
            raise ValueError(
                f"max_yaw_slip must be a non-negative angle (rad), got {max_yaw_slip!r}"
            )
        self.max_yaw_slip = float(max_yaw_slip)
        self._arm = float(np.max(np.abs(self.vehicle.axle_x)))  # the farthest axle (m)
        if not (isinstance(low_speed, (int, float)) and 0.0 < low_speed <= 1.0):
            raise ValueError(f"low_speed must lie in (0, 1], got {low_speed!r}")
        self.low_speed = float(low_speed)
        if weights is None:
            if self.mode == "slip":
                weights = (0.5, 0.5, 0.05, 0.1, 0.2, 0.2 * self.max_differential_force)
            else:
                weights = (0.05, 0.1, 0.05, 0.05, 0.05, 0.15)
        weights = tuple(float(w) for w in weights)
        if len(weights) != 6 or not all(math.isfinite(w) and w > 0 for w in weights):
            raise ValueError(f"weights must be 6 positive numbers, got {weights}")
        if not (math.isfinite(integral_limit) and integral_limit > 0):
            raise ValueError(f"integral_limit must be positive, got {integral_limit}")
        self.weights = weights
        self.integral_limit = float(integral_limit)
        inverse = 1.0 / np.square(weights)
        self._q, self._r = inverse[:5], float(inverse[5])
        # (speeds, curvatures, 5): the gains are even in the curvature (mirror symmetry)
        n_k = len(self.curvatures) if self.mode == "slip" else 1
        self.gain_table = np.empty((len(self.speeds), n_k, 5))
        for i, speed in enumerate(self.speeds):
            for j in range(n_k):
                self.gain_table[i, j] = self.gain(speed, self._table_point(i, j))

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
        """K (5,) of the Riccati solution for :meth:`model` at ``speed`` (and ``turn``)."""
        a, b = self.model(speed, turn)
        return discrete_lqr(a, b, self._q, self._r, self.cfg.control_dt)

    def _gain_at(self, speed: float, curvature: float = 0.0) -> np.ndarray:
        """The scheduled gain, bilinear in speed and |curvature| over the table."""
        v = float(np.clip(speed, self.speeds[0], self.speeds[-1]))
        table = self.gain_table
        if table.shape[1] > 1:
            k = min(abs(curvature), self.curvatures[-1])
            by_speed = np.array([[np.interp(k, self.curvatures, table[i, :, c]) for c in
                                  range(5)] for i in range(len(self.speeds))])  # fmt: skip
        else:
            by_speed = table[:, 0]
        return np.array([np.interp(v, self.speeds, by_speed[:, c]) for c in range(5)])

    def closed_loop_eigenvalues(
        self, a: np.ndarray, b: np.ndarray, speed: float, curvature: float = 0.0
    ) -> np.ndarray:
        """Continuous-time equivalents log(z)/dt (1/s) of the eigenvalues z of the sampled
        loop x[k+1] = (A_d - B_d K) x[k] for a model (A, B) of the tracking states and the
        gain scheduled at ``speed`` and ``curvature``: all real parts negative when the loop
        is stable."""
        ad, bd = zero_order_hold(a, b, self.cfg.control_dt)
        closed = ad - bd @ self._gain_at(speed, curvature)[None, :]
        return np.log(np.linalg.eigvals(closed).astype(complex)) / self.cfg.control_dt

    def _grip(self, d, speed: float, kappa: float) -> float:
        """The share of mu_x F_z the drive and differential may take (see ``grip_budget``)."""
        if not self.grip_budget:
            return 1.0
        g = self.vehicle.gravity
        cos_slope = math.sqrt(max(1.0 - d["sin_slope"] ** 2, 0.0))
        lateral = abs(speed * speed * kappa - d["gravity_body"][1])
        use = min(lateral / (self.vehicle.mu_y_max * g * max(cos_slope, 1e-3)), 1.0)
        return max(math.sqrt(1.0 - use * use), 0.2)

    def scheduled_speed(self, speed: float, target_speed: float) -> float:
        """The speed the gains and steady states are taken at: the rover's, but at least
        ``low_speed`` times the target speed (the start from rest) and 0.05 m/s."""
        return max(speed, self.low_speed * target_speed, 0.05)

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
        # a start from rest (see low_speed): the gains of low_speed V_ref, the crab angle
        # scaled by V / (low_speed V_ref), the path errors by its square root
        floor = self.low_speed * d["target_speed"]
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
        command += self._yaw_governor(d, kappa, -float(self._gain_at(speed, kappa) @ x))
        state[1] = float(np.clip(z + e * self.cfg.control_dt, -self.integral_limit,
                                 self.integral_limit))  # fmt: skip
        if self.mode == "slip":
            return self._slip_action(d, state, command, self._grip(d, speed, kappa))
        return np.concatenate([[self._drive(d, state)], self._steer_action(command)])


def _positive_int(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


class MPPIController(Controller):
    """Model predictive path integral control on the env's own compiled step: the bound.

    A privileged, model-based controller: it reads the env's full state (every wheel's
    transient slip included) and its exact model, not the observation alone, so its results
    are a bound on what the physics allows a controller, not a fair competitor of the
    others (:attr:`privileged`; the benchmark reports it apart). At every step it copies the
    rover's state into K rollouts (:class:`rover_gym.envs.rollout.Rollouts`), perturbs its
    plan of H actions with Gaussian noise, rolls the K sequences out, and moves the plan to
    the weighted mean of the sequences, weight exp(-(S - S_min) / (lambda (S_med - S_min)))
    with S a sequence's cost and lambda the ``temperature`` (relative to the spread of the
    batch's costs: the weights do not depend on the cost's units); it applies the plan's
    first action and shifts the plan by one step.

    The cost of a step (in place of the env's reward, whose tracking terms are scaled for
    learning): ``cross_track e^2 + heading e_psi^2 + speed ((ds/dt - V_ref)/V_ref)^2 +
    control_rate mean(da^2)`` with ds/dt the rate of progress along the path (so that
    driving off backwards or sideways is no way to keep the speed); a rollout that leaves
    the path (or whose integration fails) costs ``failure`` for each step left in the
    horizon; one that reaches the path's end stops costing.

    In slip steering the rollouts close a loop on the path errors (``feedback``): the action
    applied at each step of a rollout, and to the rover, is the plan's plus a linear
    feedback of the cross-track and heading errors on the differential, with the path-error
    gains of the ``lqr`` controller's Riccati solution at the rover's speed and curvature;
    the plan holds what the feedback does not. With open-loop plans (``feedback=False``)
    the bound missed the slip-steered traverses at 0.2 m/s, where the heading answers over
    tens of seconds, far beyond a horizon of a few: with the loop closed the samples are of
    a closed-loop system whose errors answer within the horizon. On those traverses that
    the loop is closed matters more than its gains (a reversed gain held the path too, the
    plan working against it).

    Where the horizon is shorter than ``lookahead`` (H steps at the target speed V_ref
    cover V_ref H dt: 0.5 m at 0.2 m/s and H = 25), a rollout still running at its end adds
    the terminal cost ``terminal (D / lookahead) (e_H + D de/ds)^2``: its cross-track error
    projected the missing D = lookahead - V_ref H dt metres further along its course
    (de/ds the rate of its cross-track error over the last step, per metre of progress).
    Without it, a horizon of a fraction of a metre cannot tell a plan that drifts off the
    path from one that stays on it (at 0.2 m/s the plan wandered off the Mars rover's 5 m
    circle without it, ``lookahead=0``); where the horizon covers ``lookahead``,
    the cost is the running cost alone.

    Args:
        samples: K rollouts per step.
        horizon: H steps of each (H control periods).
        temperature: lambda, > 0.
        noise: standard deviation of the perturbation of each action element (action units),
            one number or one per element.
        smoothing: correlation of a perturbation from one step to the next, in [0, 1)
            (an AR(1) process of the same variance; 0: white noise, which makes the plan
            chatter and the tires slide).
        seed: of the perturbations; the generator restarts at every episode start, so that
            an episode is reproducible.
        cost_weights: overrides of :attr:`COST_WEIGHTS`.
        lookahead: the distance (m) a plan must see ahead; the terminal cost makes up for
            the part the horizon does not reach (0: no terminal cost).
        feedback: close the rollouts' loop on the path errors (see above); default (None):
            on in slip steering, off in conventional steering, which it does not apply to.
    """

    name = "mppi"
    privileged = True
    COST_WEIGHTS = {
        "cross_track": 400.0,  # 1/m^2: 5 cm costs 1
        "heading": 4.0,  # 1/rad^2: small, the rover crabs on slopes
        "speed": 25.0,  # 20% costs 1
        "control_rate": 10.0,
        "failure": 1000.0,
        "terminal": 8000.0,  # 1/m^2, at a horizon that reaches no distance at all
    }

    def __init__(
        self, env, samples: int = 512, horizon: int = 30, temperature: float = 0.1,
        noise=0.1, smoothing: float = 0.8, seed: int | None = 0,
        cost_weights: dict | None = None, lookahead: float = 1.0, feedback: bool | None = None,
        **kwargs,
    ):  # fmt: skip
        super().__init__(env, **kwargs)
        from rover_gym.envs.rollout import Rollouts

        if feedback is None:
            feedback = self.mode == "slip"
        if not isinstance(feedback, (bool, np.bool_)):
            raise ValueError(f"feedback must be True, False or None, got {feedback!r}")
        if feedback and self.mode != "slip":
            raise ValueError("feedback acts on the differential: slip steering only")
        # the path-error gains of the lqr's Riccati solution (model knowledge, as the rest)
        self._lqr = LQRController(env) if feedback else None
        self.feedback = bool(feedback)

        if not (isinstance(lookahead, (int, float)) and math.isfinite(lookahead)
                and lookahead >= 0):  # fmt: skip
            raise ValueError(f"lookahead must be a non-negative distance (m), got {lookahead!r}")
        self.lookahead = float(lookahead)
        self.samples = _positive_int("samples", samples)
        self.horizon = _positive_int("horizon", horizon)
        if not (isinstance(temperature, (int, float)) and math.isfinite(temperature)):
            raise ValueError(f"temperature must be a positive number, got {temperature!r}")
        if temperature <= 0:
            raise ValueError(f"temperature must be positive, got {temperature}")
        self.temperature = float(temperature)
        noise = np.broadcast_to(np.asarray(noise, dtype=float), (self._action_size,)).copy()
        if not np.all(np.isfinite(noise) & (noise > 0)):
            raise ValueError(f"noise must be positive and finite, got {noise}")
        self.noise = noise
        if not (isinstance(smoothing, (int, float)) and 0.0 <= smoothing < 1.0):
            raise ValueError(f"smoothing must lie in [0, 1), got {smoothing!r}")
        self.smoothing = float(smoothing)
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))):
            raise ValueError(f"seed must be an integer or None, got {seed!r}")
        self.seed = seed
        weights = dict(self.COST_WEIGHTS)
        unknown = set(cost_weights or {}) - set(weights)
        if unknown:
            raise ValueError(f"unknown cost_weights {sorted(unknown)}; known: {sorted(weights)}")
        weights.update(cost_weights or {})
        if not all(math.isfinite(w) and w >= 0 for w in weights.values()):
            raise ValueError(f"cost_weights must be non-negative, got {weights}")
        self.cost_weights = weights
        self._core = env.unwrapped.core
        self._rollouts = Rollouts(env, self.samples)
        self.reset()

    def reset(self) -> None:
        """Forget the plans and restart the perturbations' generator."""
        super().reset()
        self._rng = np.random.default_rng(self.seed)
        self._plans: dict[int, np.ndarray] = {}

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        """Actions for the env's rovers (observations of shape (obs_dim,) or (N, obs_dim)
        of the env this controller was built on, in its row order)."""
        obs = np.asarray(obs)
        single = obs.ndim == 1
        n = 1 if single else obs.shape[0]
        if n != self._core.n:
            raise ValueError(f"mppi steps the env it was built on: {self._core.n} rovers, got {n}")
        if episode_start is not None and np.any(episode_start):
            starts = np.asarray(episode_start, dtype=bool).reshape(n)
            if starts.all():
                self.reset()
            for i in np.flatnonzero(starts):
                self._plans.pop(int(i), None)
        actions = np.stack([self.plan_step(i) for i in range(n)]).astype(np.float32)
        state = np.zeros((n, self.state_size))  # the plans are kept here, not in the state
        return (actions[0], state[0]) if single else (actions, state)

    def costs(
        self, result, actions: np.ndarray, previous: np.ndarray, progress: float, target: float
    ) -> np.ndarray:
        """The cost S (K,) of each rollout (see the class docstring) of ``actions`` (K, H, A)
        from a rover whose last action was ``previous`` (A,), at ``progress`` (m) along its
        path, with the target speed ``target`` (m/s)."""
        w = self.cost_weights
        k = actions.shape[0]
        rate = np.diff(result.progress, axis=1, prepend=np.full((k, 1), progress))
        rate /= self.cfg.control_dt
        step = (
            w["cross_track"] * result.cross_track**2
            + w["heading"] * result.heading_error**2
            + w["speed"] * ((rate - target) / target) ** 2
        )
        first = np.broadcast_to(previous, (actions.shape[0], 1, actions.shape[2]))
        change = np.diff(actions, axis=1, prepend=first)
        step += w["control_rate"] * np.mean(change**2, axis=2)
        ended = np.concatenate([np.zeros((k, 1), bool), result.terminated[:, :-1]], 1)
        failed = result.terminated & ~result.success
        step = np.where(ended, np.where(failed, w["failure"], 0.0), step)
        total = step.sum(axis=1)
        h = actions.shape[1]
        reach = self.lookahead - target * h * self.cfg.control_dt
        if w["terminal"] > 0 and reach > 0 and h > 1:  # the horizon falls short of lookahead
            e = result.cross_track
            slope = (e[:, -1] - e[:, -2]) / np.maximum(
                np.diff(result.progress[:, -2:], axis=1)[:, 0], 1e-6
            )
            ahead = e[:, -1] + reach * np.clip(slope, -1.0, 1.0)
            terminal = w["terminal"] * (reach / self.lookahead) * ahead**2
            total += np.where(result.terminated[:, -1], 0.0, terminal)
        return total

    def plan_step(self, row: int = 0) -> np.ndarray:
        """One MPPI iteration for rover ``row`` of the env: the action to apply now."""
        h, a = self.horizon, self._action_size
        plan = self._plans.get(row)
        if plan is None:
            plan = np.zeros((h, a))
        white = self._rng.standard_normal((self.samples, h, a))
        noise = np.empty_like(white)  # AR(1) in time: smooth perturbations, same variance
        noise[:, 0] = white[:, 0]
        c, root = self.smoothing, math.sqrt(1.0 - self.smoothing**2)
        for t in range(1, h):
            noise[:, t] = c * noise[:, t - 1] + root * white[:, t]
        noise *= self.noise
        noise[0] = 0.0  # the plan itself is one of the samples
        core = self._core
        feedback, correction = None, np.zeros(a)
        if self.feedback:
            gains = self._feedback_gains(row)
            errors = np.array(core.path_errors(row))
            feedback, correction = (gains, errors), gains @ errors
        actions = np.clip(plan[None] + noise, -1.0, 1.0)
        self._rollouts.load(core, row)
        result = self._rollouts.run(actions, feedback=feedback)
        cost = self.costs(
            result, result.actions, core.prev_action[row].copy(),
            float(core.progress[row]), float(core.target_speed[row]),
        )  # fmt: skip
        best = float(cost.min())
        spread = max(float(np.median(cost)) - best, 1e-12)
        weights = np.exp(-(cost - best) / (self.temperature * spread))
        plan = np.tensordot(weights / weights.sum(), actions, axes=1)
        self.last_plan = plan  # (H, A): the plan whose first action is applied now
        self._plans[row] = np.concatenate([plan[1:], plan[-1:]])
        return np.clip(plan[0] - correction, -1.0, 1.0)

    def _feedback_gains(self, row: int) -> np.ndarray:
        """(A, 2): the lqr's gains on the cross-track and heading errors, in differential
        action per m and per rad, at rover ``row``'s speed and its path's curvature there
        (the lqr's own floor at the start from rest)."""
        core, lqr = self._core, self._lqr
        speed = lqr.scheduled_speed(float(np.hypot(core.y[row, 3], core.y[row, 4])),
                                    float(core.target_speed[row]))  # fmt: skip
        kappa = float(core.paths.curvature[row, core.path_index[row]])
        gain = lqr._gain_at(speed, kappa)
        out = np.zeros((self._action_size, 2))
        out[1] = gain[2:4] / self.max_differential_force  # [drive, differential]
        return out


class BreakawayTurn(Controller):
    """A turn on the spot (slip steering, the ``point_turn`` task) from the breakaway force.

    At rest the wheels' lateral friction holds the rover until the differential exceeds the
    breakaway force dF_b (:func:`rover_gym.analysis.steady_state.point_turn_breakaway`, with the
    elliptical interaction when the env has it); a differential below it does not turn the
    rover at all, so a proportional law stalls short of the target. This one commands

        dF_x = -sign(e_psi) min(dF_max, dF_b (1 + margin) + gain |e_psi| dF_max)

    while |e_psi| exceeds ``band`` and nothing inside it (the rover then stops within a
    fraction of a degree: friction brakes the yaw at once), with no drive. It reads the
    heading error from the observation.

    Args:
        margin: the share of dF_b above it the turn starts with.
        gain: the differential (share of dF_max) per radian of heading error.
        band: |e_psi| (rad) inside which the differential is zero (default half the env's
            ``turn_tolerance``).
    """

    name = "breakaway_turn"
    modes = ("slip",)
    turns_on_the_spot = True

    def __init__(self, env, margin: float = 0.05, gain: float = 0.3, band=None, **kwargs):
        super().__init__(env, **kwargs)
        for key, value in (("margin", margin), ("gain", gain)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{key} must be a non-negative number, got {value!r}")
        band = 0.5 * self.cfg.turn_tolerance if band is None else band
        if not (isinstance(band, (int, float)) and 0 < band < self.cfg.turn_tolerance):
            raise ValueError(f"band must lie in (0, turn_tolerance), got {band!r}")
        self.margin, self.gain, self.band = float(margin), float(gain), float(band)
        self.breakaway = steady_state.point_turn_breakaway(self.vehicle, self.cfg.interaction)

    def _act(self, d, state):
        e = d["heading_error"]
        if abs(e) < self.band:
            return np.zeros(2)
        start = self.breakaway * (1.0 + self.margin) / self.max_differential_force
        return np.array([0.0, -math.copysign(min(1.0, start + self.gain * abs(e)), e)])


class PureLinearFeedforward(LinearFeedforward):
    """:class:`LinearFeedforward` without the path feedback: the pure feedforward of eqs. 39
    and 49 that the paper analyses."""

    name = "linear_feedforward_pure"

    def __init__(self, env, **kwargs):
        kwargs.setdefault("feedback", False)
        super().__init__(env, **kwargs)


# in the order of the evaluation tables
CONTROLLERS = {
    cls.name: cls
    for cls in (
        KinematicAckermann,
        PureLinearFeedforward,
        LinearFeedforward,
        SteadyStateFeedforward,
        PIDController,
        LQRController,
        MPPIController,
        BreakawayTurn,
    )
}


def controllers_for(steering: str, privileged: bool = True, point_turn: bool = False) -> list[str]:
    """The names of the controllers that drive ``steering`` (``"slip"`` or
    ``"conventional"``: their :attr:`Controller.modes`), in :data:`CONTROLLERS` order;
    ``privileged=False`` leaves out those that read the simulator's state (``mppi``);
    ``point_turn=True``: those of the turn on the spot instead of the path followers."""
    if steering not in STEERINGS:
        raise ValueError(f"steering must be 'slip' or 'conventional', got {steering!r}")
    return [
        name
        for name, cls in CONTROLLERS.items()
        if steering in cls.modes
        and (privileged or not cls.privileged)
        and cls.turns_on_the_spot == point_turn
    ]


def make_controller(name: str, env, **kwargs) -> Controller:
    """A controller by name (keys of :data:`CONTROLLERS`) for ``env``."""
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; controllers are {sorted(CONTROLLERS)}")
    return CONTROLLERS[name](env, **kwargs)
