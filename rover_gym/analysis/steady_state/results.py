"""The results of the steady-state solvers: one steady state, and a sweep over speed."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass
class SteadyState:
    """A steady state and its handling stability.

    Attributes:
        mode: ``"dynamic"`` (steered wheels), ``"slip"`` or ``"slip_slope"``.
        speed: V, magnitude of the velocity of G (m/s).
        u, v, r: body velocities (m/s, m/s, rad/s).
        beta: vehicle sideslip angle atan2(v, u) (rad).
        radius: R = V / r (m, signed: positive left; inf when straight).
        fx: drive force per wheel (N): the shared F_x (dynamic) or the mean F_x (slip).
        dfx: differential force dF_x per wheel (N), eq. 44; None for dynamic steering.
        alpha: sideslip angle of every wheel (rad), (2n,).
        steer: steering angle of every wheel (rad), (2n,).
        drive: drive force of every wheel (N), (2n,).
        fy, mz: lateral force (N) and aligning moment (N m) of every wheel.
        slope, heading: ground slope and yaw angle the solution holds for (rad).
        kinematic_radius: the radius that set minimum-radius steering (m), if any.
        converged: True when the residual fell below tolerance at a physical point.
        iterations: Newton iterations of the final solve.
        residual: norm of the scaled residual (forces over m g, moments over m g l).
        reason: why it did not converge ("" when it did).
        eigenvalues: of the linearized lateral-yaw equations about the solution (1/s).
        stable: all eigenvalues have negative real parts (None when not converged).
        fz: normal load of every wheel (N), (2n,).
        friction: friction utilisation of every wheel (2n,),
            sqrt((F_x / mu_x F_z)^2 + (F_y / mu_y F_z)^2): 1 at the limit of its ellipse;
            on soil the same form in the soil's capacities (the command's T / (r W) and
            the lateral force's: ``terrain.equivalent_vehicle``).
        terrain: ``"firm"`` or the :class:`~rover_gym.physics.soil.Soil` the state was
            solved on. On soil ``drive``, ``fx`` and ``dfx`` are commands (wheel torque
            over radius, the env's drive action), and the net longitudinal force of every
            wheel is ``net_force``.
        net_force: net longitudinal force of every wheel (N): the drive force on firm
            ground, the drawbar pull on soil.
        slip_ratio: slip ratio of every wheel on soil (zeros on firm ground).
        sinkage: sinkage of every wheel on soil (m; zeros on firm ground).
        control_angle: conventional steering's control angle delta_1 (rad) that
            :func:`~rover_gym.analysis.feasibility.curve_steady_state` found for the
            curve; None from the solvers that take the wheel angles as given.
    """

    mode: str
    speed: float
    u: float
    v: float
    r: float
    beta: float
    radius: float
    fx: float
    dfx: float | None
    alpha: np.ndarray
    steer: np.ndarray
    drive: np.ndarray
    fy: np.ndarray
    mz: np.ndarray
    slope: float = 0.0
    heading: float = 0.0
    kinematic_radius: float | None = None
    converged: bool = False
    iterations: int = 0
    residual: float = math.inf
    reason: str = ""
    eigenvalues: np.ndarray = field(default_factory=lambda: np.full(2, np.nan + 0j))
    stable: bool | None = None
    vehicle: str = ""
    fz: np.ndarray = field(default_factory=lambda: np.zeros(0))
    friction: np.ndarray = field(default_factory=lambda: np.zeros(0))
    terrain: object = "firm"
    net_force: np.ndarray = field(default_factory=lambda: np.zeros(0))
    slip_ratio: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sinkage: np.ndarray = field(default_factory=lambda: np.zeros(0))
    control_angle: float | None = None

    @property
    def terrain_name(self) -> str:
        """``"firm"`` or the soil's name."""
        return self.terrain if isinstance(self.terrain, str) else self.terrain.name

    @property
    def peak_friction(self) -> float:
        """The largest friction utilisation of any wheel (NaN when not converged)."""
        if not self.converged or self.friction.size == 0:
            return math.nan
        return float(np.max(self.friction))

    def to_dict(self) -> dict:
        """JSON-ready dict: angles in radians, eigenvalues as [real, imag] pairs, inf as None."""

        def num(x):
            if x is None:
                return None
            x = float(x)
            return x if math.isfinite(x) else None

        out = {
            "vehicle": self.vehicle,
            "mode": self.mode,
            "speed": num(self.speed),
            "u": num(self.u),
            "v": num(self.v),
            "r": num(self.r),
            "beta": num(self.beta),
            "radius": num(self.radius),
            "fx": num(self.fx),
            "dfx": num(self.dfx),
            "alpha": [num(a) for a in self.alpha],
            "steer": [num(a) for a in self.steer],
            "drive": [num(a) for a in self.drive],
            "fy": [num(a) for a in self.fy],
            "mz": [num(a) for a in self.mz],
            "slope": num(self.slope),
            "heading": num(self.heading),
            "kinematic_radius": num(self.kinematic_radius),
            "converged": bool(self.converged),
            "iterations": int(self.iterations),
            "residual": num(self.residual),
            "reason": self.reason,
            "eigenvalues": [[num(e.real), num(e.imag)] for e in self.eigenvalues],
            "stable": self.stable,
            "fz": [num(a) for a in self.fz],
            "friction": [num(a) for a in self.friction],
            "peak_friction": num(self.peak_friction),
            "terrain": self.terrain_name,
            "net_force": [num(a) for a in self.net_force],
            "slip_ratio": [num(a) for a in self.slip_ratio],
            "sinkage": [num(a) for a in self.sinkage],
            "control_angle": num(self.control_angle),
        }
        return out


@dataclass
class Sweep:
    """Steady states over a list of speeds (continuation from one to the next).

    Attributes:
        results: one :class:`SteadyState` per requested speed, in order.
        branch_end: the highest speed (m/s) at which the branch was followed when it ended
            before the last requested speed (no steady state beyond it), else None.
    """

    results: list[SteadyState]
    branch_end: float | None = None

    @property
    def speeds(self) -> np.ndarray:
        return np.array([res.speed for res in self.results])

    def field(self, name: str) -> np.ndarray:
        """Array of one field over the sweep (NaN where not converged)."""
        values = []
        for res in self.results:
            value = getattr(res, name)
            if value is None or not res.converged:
                value = np.nan * np.ones_like(np.asarray(getattr(res, name), dtype=float))
            values.append(np.asarray(value, dtype=float))
        return np.array(values)


# --------------------------------------------------------------------------- forces
