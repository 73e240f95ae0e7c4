"""The kinematic-prediction experiment: how far the dynamic path lies from the kinematic one."""

from __future__ import annotations

import math

import numpy as np

# the compiled physics, the agents and matplotlib are imported in the functions that use
# them: rover-bench --help and a report from a saved CSV (--summary-from) need none of it


def kinematic_prediction(
    vehicle: str,
    speeds=(0.1, 0.5, 1.0, 2.0),
    slopes_deg=(0.0, 10.0),
    radius: float = 10.0,
    distance: float = 10.0,
) -> list[dict]:
    """Deviation after ``distance`` metres between the kinematic and the dynamic path.

    Inputs held: minimum-radius steering for the kinematic radius ``radius`` (eq. 34) and the
    speed (a PI loop on the drive force). The kinematic model moves G on the circle of radius
    R_kin with the kinematic sideslip (eqs. 17-19), whatever the slope; the dynamic model is
    the paper's eq. 27 (quasi-static tires, :func:`rover_gym.physics.dynamics.derivatives`)
    integrated with ``scipy.integrate.solve_ivp``, started at the kinematic velocities.
    """
    from scipy.integrate import solve_ivp

    from rover_gym.physics import dynamics, kinematics, steering
    from rover_gym.physics.vehicles import get

    veh = get(vehicle)
    delta = float(steering.min_radius_angle(veh, radius))
    steer = steering.ackermann_angles(veh, delta, -delta)
    kp, ki = 0.5 * veh.mass / veh.n_wheels, 0.2 * veh.mass / veh.n_wheels  # speed loop (N s/m)
    rows = []
    for slope_deg in slopes_deg:
        slope = math.radians(slope_deg)
        for speed in speeds:
            kin = kinematics.kinematic_steady_state(veh, delta, -delta, speed)

            def rhs(t, y, speed=speed, slope=slope):
                error = speed - math.hypot(y[3], y[4])
                drive = y[7] + kp * error
                d = dynamics.derivatives(veh, y[:6], steer, drive, slope=slope)
                return np.concatenate([d, [math.hypot(y[3], y[4]), ki * error]])

            def reached(t, y):
                return y[6] - distance

            reached.terminal = True
            y0 = np.array([0.0, 0.0, 0.0, kin.u, kin.v, kin.r, 0.0, kin.fx])
            sol = solve_ivp(
                rhs,
                (0.0, 10 * distance / speed),
                y0,
                method="LSODA",
                rtol=1e-8,
                atol=1e-10,
                events=reached,
            )
            end = sol.y[:2, -1]
            # the kinematic point at the same distance: velocity direction beta + s / R
            beta, r_kin = kin.beta, kin.radius
            angle = distance / r_kin
            kx = r_kin * (math.sin(beta + angle) - math.sin(beta))
            ky = -r_kin * (math.cos(beta + angle) - math.cos(beta))
            rows.append(
                {
                    "vehicle": vehicle,
                    "slope_deg": slope_deg,
                    "speed": speed,
                    "kinematic_radius": radius,
                    "deviation_after_10m": float(np.hypot(end[0] - kx, end[1] - ky)),
                    "dynamic_end_x": float(end[0]),
                    "dynamic_end_y": float(end[1]),
                    "kinematic_end_x": kx,
                    "kinematic_end_y": ky,
                }
            )
    return rows


# one colour and line style per controller, the same in every panel and plot
