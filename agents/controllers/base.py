"""The interface every controller shares with a trained agent, and the speed loop."""

from __future__ import annotations

import math

import numpy as np

from rover_gym import tasks
from rover_gym.analysis.steady_state.terrain import equivalent_vehicle, soil_contact
from rover_gym.envs.layout import ObsSource
from rover_gym.physics import steering
from rover_gym.physics.steering import STEERINGS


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
        # the ground the models take: on soil the soil's wheels (steady states solve on it)
        # and the rover with the soil's tire constants for the linear models
        self.terrain = cfg.terrain
        self.contact = soil_contact(cfg.vehicle, cfg.terrain)
        self.model_vehicle = equivalent_vehicle(cfg.vehicle, self.contact)
        # the share of the drive action a wheel may take: all of it on firm ground; on soil
        # up to the command of the soil's peak drawbar pull (traction control: past it the
        # wheel digs itself in)
        self.drive_share = 1.0
        if self.contact is not None:
            per_wheel = cfg.vehicle.weight / cfg.vehicle.n_wheels
            share = self.contact.peak_pull_command * per_wheel / base.params.max_drive_force
            self.drive_share = float(min(share, 1.0))
        self.mode = cfg.steering
        self.steer_mode = cfg.steer_mode
        # the scales and periods the env derives from its configuration
        self.params = base.params
        self.max_drive_force = self.params.max_drive_force
        self.max_differential_force = self.params.max_differential_force
        self.max_steer_angle = self.params.max_steer_angle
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
        # with the env's slope preview, the ground ahead is the one the models take (on
        # the benchmark's generated terrain a 1 m preview followed fewer paths than the
        # ground under the rover, docs/benchmark.md, uneven terrain: the family runs
        # without it)
        if "gravity_x_ahead" in self._layout.names:
            self._at["gravity_x"] = self._layout.index("gravity_x_ahead")
            self._at["gravity_y"] = self._layout.index("gravity_y_ahead")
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
        veh = self.vehicle
        headroom = min(headroom, self.drive_share)
        error = (d["target_speed"] - d["speed"]) / d["target_speed"]
        # the command that rolls a wheel: f_r F_z on firm ground, the soil's towing command
        resistance = self.params.rolling_resistance if self.contact is None else self.contact.towing
        per_wheel = resistance * veh.weight / veh.n_wheels
        per_wheel -= veh.mass * d["gravity_body"][0] / veh.n_wheels  # climb the slope's pull
        if self.mode == "slip":
            per_wheel -= veh.mass * d["v"] * d["r"] / veh.n_wheels  # eq. 48
        ff = per_wheel / self.max_drive_force
        drive = ff + self.kp_speed * error + self.ki_speed * state[0]
        limit = max(headroom, 0.05)
        if (abs(drive) < limit or drive * error < 0) and abs(error) < self.speed_integral_band:
            state[0] = float(np.clip(state[0] + error * self.params.control_dt, -5.0, 5.0))
        return float(np.clip(drive, -limit, limit))

    def _differential_budget(self, budget: float = 1.0) -> float:
        """The share of the action range :meth:`_slip_action` gives the differential within
        ``budget``: no more than the drive share either."""
        return min(budget, self.drive_share)

    def _slip_action(self, d: dict, state: np.ndarray, dfx: float, budget: float = 1.0):
        """[drive, differential] with the differential first, within ``budget`` (a share of
        the action range, :meth:`_differential_budget`): the drive gets what is left."""
        budget = self._differential_budget(budget)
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
