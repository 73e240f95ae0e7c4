"""Reference controllers for the rover environments, with the SB3 policy interface.

Every controller has ``predict(obs, state=None, episode_start=None, deterministic=True)``
returning ``(actions, state)`` like an SB3 policy, so SB3's ``evaluate_policy`` and the
benchmark treat controllers and trained agents alike. They read only the env's documented
observation (see the env docstring) plus what they are given at construction: the env's
configuration (target speed, scales) and the vehicle parameters. They never read the
simulator state.

All of them turn the path into a commanded path curvature and map it to an action with
their own model of the rover:

- :class:`KinematicAckermann`: pure pursuit on the look-ahead geometry, steering from the
  minimum-radius kinematic law (eq. 34). Trusts the kinematic model, ignores slip.
- :class:`LinearFeedforward`: the steering angle (eq. 39) or differential force (eq. 49)
  that the linearized model gives for the commanded curvature at the current speed, with
  optional feedback on the cross-track and course errors (``feedback=False``: the pure
  feedforward of the paper's analysis).
- :class:`SteadyStateFeedforward`: the same with the nonlinear steady states of
  :mod:`rover_gym.steady_state`, tabulated over curvature and speed at construction, plus
  the slope compensation of eq. 52 (slip) or its steered-wheel analogue.
- :class:`PIDController`: PID on cross-track error plus heading, no model.

A speed loop (PI on the speed error, with rolling-resistance and slope feedforward) sets the
drive action of all of them. Controller state (the loop integrators) is carried per env in
the returned ``state`` array and also kept internally, so ``action, _ = c.predict(obs)`` in a
loop works too; ``episode_start`` (or :meth:`reset`) clears it.
"""

from __future__ import annotations

import math

import numpy as np

from rover_gym import linear, steady_state, steering
from rover_gym.envs.layout import ObsSource

__all__ = [
    "Controller",
    "KinematicAckermann",
    "LinearFeedforward",
    "SteadyStateFeedforward",
    "PIDController",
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
    modes: tuple[str, ...] = ("slip", "conventional")
    state_size = 2  # speed integral, cross-track integral

    def __init__(self, env, speed_gains=(0.5, 0.3)):
        base = env.unwrapped
        cfg = base.cfg
        if cfg.steering not in self.modes:
            raise ValueError(f"{type(self).__name__} does not drive {cfg.steering} steering")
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
        at that bound (anti-windup).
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
        if abs(drive) < limit or drive * error < 0:
            state[0] = float(np.clip(state[0] + error * cfg.control_dt, -5.0, 5.0))
        return float(np.clip(drive, -limit, limit))

    def _slip_action(self, d: dict, state: np.ndarray, dfx: float) -> np.ndarray:
        """[drive, differential] with the differential first: the drive gets what is left."""
        differential = float(np.clip(dfx / self.max_differential_force, -1.0, 1.0))
        return np.array([self._drive(d, state, 1.0 - abs(differential)), differential])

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

    Slip steering: dF_x(curvature, speed) from :func:`~rover_gym.steady_state.slip_steady_state`
    plus the closed-form slope term of eq. 52 (:func:`~rover_gym.steady_state.slip_slope_straight`).
    Conventional: the control angle delta_1 whose dynamic steady state
    (:func:`~rover_gym.steady_state.dynamic_steady_state`) has the commanded curvature, plus
    the angle that keeps a straight traverse straight on the slope (r = 0).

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
            for i, speed in enumerate(self.speeds):
                last = 0.0
                for j, k in enumerate(self.curvatures[1:], start=1):
                    res = steady_state.slip_steady_state(veh, 1.0 / k, speed)
                    last = res.dfx if res.converged else last  # beyond friction: saturate
                    table[i, j] = last
            # keep the branch where more dF_x gives more curvature (the stable one, d(1/R)/d(dF_x)
            # > 0); past the peak of dF_x the steady states of a sharp turn are unstable
            self.table = np.maximum.accumulate(table, axis=1)
            slopes = np.radians(np.linspace(0.0, 25.0, 11))
            self.slope_grid = slopes
            self.slope_dfx = np.array(
                [
                    steady_state.slip_slope_straight(veh, a).dfx or 0.0 if a > 0 else 0.0
                    for a in slopes
                ]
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
            for i, speed in enumerate(self.speeds):
                got_k, got_d = [0.0], [0.0]
                for delta in deltas:
                    steer = self._wheel_angles(delta)
                    res = steady_state.dynamic_steady_state(veh, None, speed, steer=steer)
                    if res.converged and res.r > got_k[-1] * speed:
                        got_k.append(res.r / speed)
                        got_d.append(delta)
                table[i] = np.interp(self.curvatures, got_k, got_d, right=got_d[-1])
                # beyond the last reachable curvature extrapolate with the kinematic slope
                beyond = self.curvatures > got_k[-1]
                table[i, beyond] = got_d[-1] + (self.curvatures[beyond] - got_k[-1]) * (
                    got_d[-1] / max(got_k[-1], 1e-9)
                )
            self.table = table
            self.slope_grid = np.radians(np.linspace(0.0, 25.0, 11))
            self.slope_delta = np.array([self._slope_delta(a) for a in self.slope_grid])

    def _wheel_angles(self, delta: float) -> np.ndarray:
        veh = self.vehicle
        if self.steer_mode == "front":
            angles = steering.ackermann_angles(veh, delta, 0.0)
            angles[2:] = 0.0
            return angles
        return steering.ackermann_angles(veh, delta, -delta)

    def _slope_delta(self, slope: float) -> float:
        """Control angle that gives r = 0 across ``slope`` at the target speed (heading 0;
        the middle of ``target_speed_range`` when the env draws one per episode)."""
        if slope == 0.0:
            return 0.0
        from scipy.optimize import brentq

        speed = self.cfg.target_speed
        if self.cfg.target_speed_range is not None:
            speed = 0.5 * sum(self.cfg.target_speed_range)

        def yaw_rate(delta):
            res = steady_state.dynamic_steady_state(
                self.vehicle, None, speed, slope=slope, steer=self._wheel_angles(delta)
            )
            return res.r if res.converged else math.nan

        lo, hi = -0.3, 0.3
        f_lo, f_hi = yaw_rate(lo), yaw_rate(hi)
        if not (math.isfinite(f_lo) and math.isfinite(f_hi)) or f_lo * f_hi > 0:
            return math.nan
        return brentq(yaw_rate, lo, hi, xtol=1e-8)

    def _lookup(self, curvature: float, speed: float) -> float:
        sign = math.copysign(1.0, curvature)
        k = min(abs(curvature), self.curvatures[-1])
        v = float(np.clip(speed, self.speeds[0], self.speeds[-1]))
        row = np.array(
            [np.interp(k, self.curvatures, self.table[i]) for i in range(len(self.speeds))]
        )
        return sign * float(np.interp(v, self.speeds, row))

    def _slope_term(self, d) -> float:
        slope = math.asin(min(d["sin_slope"], 0.999))
        if slope == 0.0:
            return 0.0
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
    )
}


def controllers_for(steering: str) -> list[str]:
    """The names of the controllers that drive ``steering`` (``"slip"`` or
    ``"conventional"``: their :attr:`Controller.modes`), in :data:`CONTROLLERS` order."""
    if steering not in ("slip", "conventional"):
        raise ValueError(f"steering must be 'slip' or 'conventional', got {steering!r}")
    return [name for name, cls in CONTROLLERS.items() if steering in cls.modes]


def make_controller(name: str, env, **kwargs) -> Controller:
    """A controller by name (keys of :data:`CONTROLLERS`) for ``env``."""
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; controllers are {sorted(CONTROLLERS)}")
    return CONTROLLERS[name](env, **kwargs)
