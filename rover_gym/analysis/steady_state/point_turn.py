"""The breakaway force of a turn on the spot (section 4.3.1)."""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from ...physics.vehicles import VehicleParams
from ...physics.vehicles import get as get_vehicle


def point_turn_breakaway(vehicle: VehicleParams | str, interaction: bool = True) -> float:
    """The differential force dF_x (N per wheel) at which a slip-steered rover at rest on
    flat ground starts to turn on the spot (closed form, quasi-static).

    The differential (eq. 44: F_x = -dF_x on the left wheels, +dF_x on the right, no net
    force) is a pure couple dF_x sum|y_i|. The body starts to turn about some point
    (c, .) of its x axis; every wheel then slides sideways (its rolling direction is free)
    with a lateral velocity proportional to x_i - c, so the lateral friction resists with
    the moment sum |x_i - c| mu_y F_z,i E_i, with E_i = sqrt(1 - (dF_x / (mu_x F_z,i))^2)
    the elliptical interaction (5.1.4; 1 without it). The rover turns first about the c
    that resists least (the load-weighted median of the x_i), so the breakaway is the
    least dF_x with

        dF_x sum|y_i| = min_c sum |x_i - c| mu_y F_z,i E_i(dF_x).

    With equal loads it is dF_x = mu_y F_z X / sqrt(T^2 + (mu_y X / mu_x)^2), with
    T = sum|y_i| and X = min_c sum|x_i - c| (X / T mu_y F_z without the interaction).
    Rolling resistance (zero at rest) and the aligning moments are left out.
    """
    vehicle = get_vehicle(vehicle) if isinstance(vehicle, str) else vehicle
    x, y = np.asarray(vehicle.wheel_x, float), np.asarray(vehicle.wheel_y, float)
    fz = np.asarray(vehicle.wheel_loads(), float)
    lever_sum = float(np.sum(np.abs(y)))

    def resisting(dfx: float) -> float:
        grip = vehicle.mu_y_max * fz
        if interaction:
            grip = grip * np.sqrt(np.clip(1.0 - (dfx / (vehicle.mu_x_max * fz)) ** 2, 0.0, 1.0))
        # sum |x_i - c| w_i is convex piecewise linear in c: its minimum is at an x_i
        return float(min(np.sum(np.abs(x - c) * grip) for c in x))

    if not interaction:
        return resisting(0.0) / lever_sum

    top = float(vehicle.mu_x_max * fz.min())  # the drive cannot give more
    excess = lambda dfx: dfx * lever_sum - resisting(dfx)  # noqa: E731
    if excess(top) < 0.0:
        return math.inf  # friction holds the rover at any differential the wheels can give
    return float(brentq(excess, 0.0, top, xtol=1e-12))
