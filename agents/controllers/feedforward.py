"""Feedforward from the linearized model (eqs. 39, 49) and from the nonlinear steady states,
with feedback on the path errors."""

from __future__ import annotations

import math

import numpy as np

from rover_gym.analysis import steady_state
from rover_gym.analysis.feasibility import curve_steady_state
from rover_gym.physics import linear, steering

from .base import Controller, kinematic_steer_angle


def _steer_gains(vehicle, steer_mode: str) -> np.ndarray:
    if steer_mode == "front":
        gains = np.zeros(vehicle.n_axles)
        gains[0] = 1.0
        return gains
    return steering.linear_steer_gains(vehicle)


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
            self._models[key] = linear.linear_model(
                self.model_vehicle, key, steer_gains=self._steer_k
            )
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
                    res = steady_state.slip_steady_state(veh, 1.0 / k, speed, terrain=self.terrain)
                    last = (res.dfx, res.beta) if res.converged else last  # beyond: saturate
                    table[i, j], beta[i, j] = last
                    self.slip_states[i][j] = res if res.converged else None
            self.beta_table = beta
            # keep the branch where more dF_x gives more curvature (the stable one, d(1/R)/d(dF_x)
            # > 0); past the peak of dF_x the steady states of a sharp turn are unstable
            self.table = np.maximum.accumulate(table, axis=1)
            slopes = np.radians(np.linspace(0.0, 25.0, 11))
            self.slope_grid = slopes
            straight = [self._slip_straight(a) for a in slopes[1:]]
            self.slope_dfx = np.array(
                [0.0] + [(res.dfx or 0.0) if res.converged else 0.0 for res in straight]
            )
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
                    res = steady_state.dynamic_steady_state(
                        veh, None, speed, steer=steer, terrain=self.terrain
                    )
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

    def _middle_speed(self) -> float:
        """The target speed, or the middle of ``target_speed_range`` when the env draws one
        per episode."""
        if self.cfg.target_speed_range is not None:
            return 0.5 * sum(self.cfg.target_speed_range)
        return self.cfg.target_speed

    def _slip_straight(self, slope: float):
        """The slip-steered straight traverse of ``slope``: eq. 52's closed form on firm
        ground (the body along the contour line; the sideslip there is a degree or two); on
        soil the Newton solve at the middle target speed (the soil's forces depend on the
        commands, so no closed form holds) with the rover travelling along the contour
        line, its yaw turned up-slope by the sideslip (``course=True``), which on soil is
        large (0.2 rad for the Mars rover on lunar soil at 10 degrees), so that the share
        of the slope's pull along the body matters."""
        if self.contact is None:
            return steady_state.slip_slope_straight(self.vehicle, slope)
        return curve_steady_state(
            self.vehicle, "slip", 0.0, self._middle_speed(), slope, 0.0,
            terrain=self.terrain, course=True,
        )  # fmt: skip

    def _wheel_angles(self, delta: float) -> np.ndarray:
        return steering.control_steer(self.vehicle, delta, self.steer_mode)

    def _slope_delta(self, slope: float) -> tuple[float, float]:
        """Control angle that gives r = 0 across ``slope`` at the target speed (the middle
        of ``target_speed_range`` when the env draws one per episode), and the sideslip
        angle beta of that steady state (NaN, NaN where there is none): the conventional
        straight line of :func:`~rover_gym.analysis.feasibility.curve_steady_state`, on
        firm ground with the body along the contour line, on soil travelling along it (the
        yaw turned up-slope by the sideslip, as in :meth:`_slip_straight`)."""
        if slope == 0.0:
            return 0.0, 0.0
        res = curve_steady_state(
            self.vehicle, "conventional", 0.0, self._middle_speed(), slope, 0.0,
            steer_mode=self.steer_mode, max_steer_angle=self.max_steer_angle,
            terrain=self.terrain, course=self.contact is not None,
        )  # fmt: skip
        return (res.control_angle, res.beta) if res.converged else (math.nan, math.nan)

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


class PureLinearFeedforward(LinearFeedforward):
    """:class:`LinearFeedforward` without the path feedback: the pure feedforward of eqs. 39
    and 49 that the paper analyses."""

    name = "linear_feedforward_pure"

    def __init__(self, env, **kwargs):
        kwargs.setdefault("feedback", False)
        super().__init__(env, **kwargs)
