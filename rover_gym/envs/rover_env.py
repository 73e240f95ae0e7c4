"""Gymnasium environments: slip-steered and conventionally steered rovers following paths."""

from __future__ import annotations

import importlib

import gymnasium as gym

from .config import ENV_KWARGS, build_config
from .core import RoverCore
from .render import Renderer

__all__ = [
    "RoverEnv",
    "SlipSteerRoverEnv",
    "ConventionalSteerRoverEnv",
    "ENV_KWARGS",
    "steering_of",
    "env_class",
]


_DOC_COMMON = """
    ## Arguments (keyword arguments of ``gym.make``; unknown ones raise ``TypeError``)

    | kwarg | default | meaning |
    |---|---|---|
    | ``vehicle`` | ``"mer"`` | ``"mer"``, ``"lrv"`` or a ``VehicleParams`` |
    | ``task`` | ``"random"`` | ``"circle"``, ``"straight"``, ``"figure_eight"``, ``"slalom"``, ``"traverse_turn"``, ``"random"`` (``"path"`` when ``path`` is given); ``"point_turn"`` (slip steering only): turn on the spot, see Turning on the spot |
    | ``turn_angle`` | random | point_turn: the heading change (rad, positive left, 0 < abs <= pi); by default drawn per episode with abs in [pi/6, pi] and either sign |
    | ``turn_tolerance`` | 0.02 | point_turn: the heading error (rad) within which a turn is finished at standstill |
    | ``path`` | None | the user's own path, in place of ``task``: an (N, 2) array of waypoints (m), a CSV file of x, y columns, or a ``rover_gym.tasks.Path``; waypoints are fitted by ``tasks.from_waypoints`` (a cubic spline in chord length, natural ends, curvature at most 1 / ``min_path_radius``) |
    | ``target_speed`` | 1.0 | reference speed (m/s) |
    | ``target_speed_range`` | None | (low, high): a uniform random target speed per episode (m/s), then also the last observation element |
    | ``control_dt`` | 0.1 | control period (s) |
    | ``substeps`` | 4 | RK4 substeps per control period (25 ms), more where a rover's wheels are fast (see Integration) |
    | ``integrator`` | ``"rk4"`` | the substeps' method: ``"rk4"`` or ``"etdrk4"``, exponential RK4 with the tire lag taken exactly and never more than ``substeps`` (see Integration) |
    | ``interaction`` | True | elliptical Fx-Fy interaction (paper 5.1.4) |
    | ``rolling_resistance`` | 0.02 | rolling resistance coefficient f_r (force f_r F_z per wheel) |
    | ``max_episode_steps`` | 1000 (registered) | truncation (TimeLimit) |
    | ``randomize`` | off | ``True`` or a dict of relative half-ranges for ``mass``, ``yaw_inertia``, ``mu``, ``cornering_stiffness``, ``slope``, drawn per episode |
    | ``render_mode`` | None | ``"rgb_array"`` or ``"human"`` (pygame) |
    | ``slope_deg`` | 0 (10 on the Slope ids) | lateral slope of the ground (degrees), Y up-slope |
    | ``slope_deg_range`` | None | (low, high): a uniform random slope per episode |
    | ``radius`` | task default | circle / figure-eight / traverse-turn radius (m) |
    | ``path_length`` | task default | straight, slalom and random path length (m), traverse-turn leg |
    | ``min_path_radius`` | 5.0 | tightest radius of the random paths and of a fitted ``path`` (m) |
    | ``max_cross_track`` | 2.0 | termination threshold (m) |
    | ``max_wheel_speed`` | 3.0 | motors give no force above 1.1 times this wheel speed (m/s) |
    | ``max_drive_power`` | mu_x F_z * max_wheel_speed / 2 | motor power limit per wheel (W) |
    | ``relaxation_length`` | 0.1 | tire relaxation length sigma (m) |
    | ``lag_damping_ratio`` | 1.0 | tire-lag damping relative to critical |
    | ``lookahead`` | (0, 1, 2, 4, 8) | path curvature look-ahead distances (m) |
    | ``reward_weights`` | see Rewards | dict overriding the weights |
    | ``initial_offset`` | (0.25, 0.1, 1.0) | reset: uniform lateral offset (m), heading offset (rad), speed fraction of target |
    | ``obs_noise`` | 0 (off) | Gaussian observation noise: one standard deviation or one per observation element, in the observation's (scaled) units; the result is clipped to the space. The info and the physics stay noise-free |
    | ``action_noise`` | 0 (off) | Gaussian actuator noise added to the applied action: one standard deviation or one per action element (action units, before clipping) |
    | ``action_delay`` | 0 | actions applied this many control periods late (zero action in an episode's first periods) |
    | ``steer_mode`` | ``"ackermann"`` | conventional steering only: ``"ackermann"`` (minimum radius, eq. 34), ``"two_angle"`` (delta_1 and delta_n commanded) or ``"front"`` (front axle only) |
    | ``max_steer_angle`` | 30 degrees | conventional steering only: the control angle (rad) at a steering action of 1 |
    | ``max_steer_rate`` | None | conventional steering only: a steering rate limit (rad/s), applied once per control period |
    | ``backend`` | ``"auto"`` | ``"auto"`` or ``"numba"``: the env step has one implementation, compiled by numba; ``NUMBA_DISABLE_JIT=1`` (set before the import) runs the same functions as Python, for a debugger |
    | ``terrain`` | ``"firm"`` | the ground: ``"firm"`` (the paper's tire law) or soft soil, a soil preset name (``rover_gym.soil_names()``) or a ``rover_gym.physics.soil.Soil``; see Soft soil |
    | ``height_field`` | None | uneven ground: a ``rover_gym.terrain.HeightField`` in the env's x, y frame, shared by every rover, which sets the slope in place of ``slope_deg``; see Height fields |
    | ``terrain_profile`` | None | generated uneven ground: a ``rover_gym.terrain.TerrainProfile`` or a dict of its fields; each episode draws its map from a pool (not beside ``height_field``); see Height fields |
    | ``terrain_maps`` | 16 | with ``terrain_profile``: the number of maps in the pool |
    | ``terrain_seed`` | 0 | with ``terrain_profile``: the seed the pool's maps are generated from |
    | ``slope_preview`` | None | on uneven ground: a distance d (m); the observation gains the gravity components of the ground under the rover moved d ahead along its heading (``gravity_x_ahead``, ``gravity_y_ahead``), which the controllers then take |

    ## Observation Space

    ``Box(-10, 10, (obs_dim,), float32)``, every element O(1) (clipped to +-10):

    | index | element | scaling |
    |---|---|---|
    | 0, 1 | body velocities u, v | / target_speed |
    | 2 | yaw rate r | * 5 m / target_speed |
    | 3 | cross-track error (positive: G left of the path) | / max_cross_track |
    | 4 | heading error psi - path heading | rad |
    | 5 | speed error V - target | / target_speed |
    | 6 .. 6+K-1 | path curvature at each look-ahead distance | * 5 m |
    | next 2 | the slope's gravity components in the body frame (what an IMU sees) | / (0.25 g) |
    | next A | the previous action | as applied (clipped) |
    | (conventional) next 2 | the control angles delta_1, delta_n | / max_steer_angle |
    | (with ``target_speed_range``) last | the episode's target speed | m/s |

    "target speed" above is the episode's: ``target_speed``, or the draw from
    ``target_speed_range`` (``env.unwrapped.target_speed``, ``info["target_speed"]`` at reset).

    ## Rewards

    The sum of named terms, each returned in ``info["reward_terms"]``:
    ``progress`` (+1 per step on the path at the target speed, capped there), ``cross_track``
    (-(e / max_cross_track)^2), ``heading`` (-0.5 e_psi^2), ``speed`` (-0.5 (dV/V)^2),
    ``control_effort`` (-0.01 mean a^2), ``control_rate`` (-0.1 mean (a - a_prev)^2).

    ## Starting State

    At the start pose of the path (the named tasks start at the origin heading +X, across
    the slope; a ``path`` at its first waypoint, heading along it), with a uniform lateral
    offset along the path's normal, heading offset and speed drawn from the env's seeded
    RNG (``initial_offset``); tire slips at their quasi-static values.
    ``reset(options={"initial_state": [X, Y, psi, u, v, r]})`` starts from a given state,
    ``options={"slope_deg": s}`` on a given slope, ``options={"target_speed": v}`` with a
    given target speed (m/s), ``options={"path": P}`` on the path P (as the ``path`` kwarg)
    for this episode only: the next reset without it returns to the env's own path,
    ``options={"terrain_map": k}`` on map k of generated terrain. The
    slope's frame is the world's (Y up-slope) whatever the path's direction.

    ## Turning on the spot

    ``task="point_turn"`` (the slip-steering ids; the conventional ones refuse it): the
    rover starts at rest at the origin (heading offset drawn as usual) and must turn by
    ``turn_angle`` and stop. The observation keeps its layout: the heading error is psi
    minus the target heading, the "cross-track error" the distance of G from the turn
    point (the episode ends when it exceeds ``max_cross_track``), the speed error the speed
    of G (the target is rest), the curvatures zero. The reward terms keep their names:
    ``progress`` is the reduction of abs(heading error) per step over the reference yaw
    rate's (``target_speed`` divided by the farthest wheel's distance from G, so the
    outer wheels roll at about ``target_speed``), capped at 1; ``cross_track`` penalises
    that drift, ``heading`` the heading error, ``speed`` (V / target_speed)^2, and the
    control terms are the usual ones. Success (``info["success"]``): abs(heading error)
    below ``turn_tolerance`` with the speed of G below 0.01 m/s and abs(yaw rate) below
    0.01 rad/s. ``reset(options={"turn_angle": a})`` sets this episode's turn;
    ``info["path_length"]`` is 0. At rest the wheels' lateral friction holds the rover
    until the differential exceeds the breakaway force
    (``rover_gym.analysis.steady_state.point_turn_breakaway``); the ``breakaway_turn`` controller
    drives the task.

    ## Noise and delay

    Off by default (the trajectories are then those of an env without the feature, bit for
    bit). Each rover draws its noise from its own generator, seeded from the env's RNG at
    every reset (after the episode's other draws, so a seed gives the same paths and starts
    with noise on or off, and a vector env draws what its single envs draw). The action
    applied in a period is the one given ``action_delay`` periods before plus the actuator
    noise, clipped; the observation's previous action and the reward's control terms are
    those of the applied action. A non-finite action raises when it is given.

    ## Soft soil

    With ``terrain`` a soil, each wheel meets the soil of the terramechanics model
    (``rover_gym.physics.terramechanics``, by its table ``rover_gym.physics.soil_table``)
    instead of the tire law. The drive action then commands each wheel's torque over its
    radius, T / r, within the motors' power and speed limits: the wheel spins (quasi-
    statically) until the soil takes that torque, and the soil returns the slip ratio, the
    sinkage and the net longitudinal force, the drawbar pull: the torque's force less the
    soil's resistance, which comes from compacting the soil under the wheel (the more it
    sinks, the more; and it sinks more the more it slips) and is scaled by
    tanh(v_l / 0.01 m/s) so that a wheel at rest is not pushed. The lateral force depends on
    the transient slip angle of the tire lag and on the slip ratio: a slipping wheel has
    less of the soil's strength left to hold sideways. The torque the soil can take is
    bounded (a wheel at 95% slip); the firm law's friction ellipse, rolling resistance
    coefficient and aligning moment do not apply. ``drive_power`` is torque times wheel
    speed, so slip costs energy, and ``rolling_power`` is what the soil takes of it (the
    drive power less the net force's). The wheels' radius and width come from the
    vehicle (``VehicleParams.wheel_radius``, ``wheel_width``). On a slip-steered turn the
    inner wheels brake, and the soil's braking forces are those of a skidding wheel.

    ## Height fields

    With ``height_field``, the ground under the rover is the least-squares plane through
    its wheels' contact points on the height field, found at every control period's start
    (and at the episode's start, for the first observation): its slope and the direction it
    rises towards take the place of the sloped envs' one plane, with the same load model
    (each wheel's flat-ground load times the cosine of the local slope: a suspension that
    keeps every wheel on the ground with its flat-ground share) and the same gravity
    components, in the observation too, measured from the local plane's contour line. Each
    wheel also stands on its own patch of the height field: where the patch tilts from the
    plane (a bump's face, a crater's wall), the patch's normal pushes the rover along the
    plane, back on a face rising ahead of the wheel, on where it falls away (to first order
    in the tilt; the model page). A height field that is one plane rising along +y at the
    sloped env's angle gives the sloped env's trajectories. ``info["slope"]`` is the local
    slope.

    With ``terrain_profile``, the terrain is generated (``rover_gym.terrain.generate_terrain``:
    fractal roughness, craters, a mean slope): ``terrain_maps`` maps of the profile, drawn
    once per process from ``terrain_seed`` and shared by every rover and env, and each
    episode draws one of them from the env's seeded RNG (the draw after the others, so that
    the paths and offsets are those of the same seed without terrain): the same seed gives
    the same terrain in a single env, a vector env's rover and the SB3 batch env.
    ``reset(options={"terrain_map": k})`` picks map k, and ``episode_height_field()`` (the
    vector env: ``episode_height_field(i)``) returns the map under the episode, for the
    feasibility certificate or a plot.

    With ``slope_preview=d``, the ground is also found under the rover moved d metres
    ahead along its heading (the same least-squares plane, at the same heading), and the
    observation gains its gravity components, ``gravity_x_ahead`` and ``gravity_y_ahead``,
    after ``gravity_y``: what the slope will be, a body length or so before the wheels
    reach it. The reference controllers take the ground ahead in place of the ground under
    them where the env previews it.

    ## Episode End

    Terminated when |cross-track| exceeds ``max_cross_track`` (``info["success"]=False``),
    at the end of the path (``info["success"]=True``), when the simulation diverges
    (``info["sim_unstable"]=True``, the observation is that of the last finite state), or on
    soft soil when a wheel has sunk to its axle (``info["immobilised"]=True``), or on a
    height field when a wheel has left the map (``info["off_map"]=True``).
    Truncated by ``max_episode_steps``.

    ## Info

    ``state`` ([X, Y, psi, u, v, r]), ``reward_terms``, per wheel ``wheel_slip_angle``,
    ``wheel_steer``, ``wheel_fx``, ``wheel_fy``, ``wheel_mz``, ``wheel_fz``,
    ``wheel_motor_force`` (before rolling resistance), ``friction_utilisation`` (the share
    of the wheel's capacity, 1 at its limit: on firm ground of the friction ellipse,
    sqrt((F_x / mu_x F_z)^2 + (F_y / mu_y F_z)^2); on soil the same form with the motor's
    command over the soil's torque capacity and the lateral force over its lateral capacity,
    the measure of the feasibility certificate), ``wheel_slip_ratio`` and ``wheel_sinkage``
    (m; both 0 on firm ground, whose law has neither);
    ``drive_power`` (sum of motor force times wheel speed), ``rolling_power`` and
    ``sliding_power`` (the work of the tire forces against sliding), all in W and averaged
    over the step; ``drive_energy``, ``rolling_energy`` and ``sliding_energy`` (J, since
    reset; kinetic plus potential energy changes by drive - rolling - sliding), ``cross_track``,
    ``heading_error``, ``speed``, ``progress``, ``path_length``, ``slope``, ``success``,
    ``sim_unstable``, ``immobilised``, ``off_map``.

    ## Integration

    Eq. 27 with a first-order tire lag (relaxation length sigma, critical damping of each
    wheel's share of the mass on the lateral stiffness C/sigma): the transient slip of every
    wheel relaxes towards v_t/|v_l|, so every steady state equals the paper's quasi-static
    one, and at standstill the tire is a stiff spring instead of a singular slip angle.
    RK4 at control_dt / substeps (25 ms by default: halving it moves a 20 s path by about
    1 mm; states below 1e-100 are set to 0 after each control period, so a coasting rover
    never slows the arithmetic with subnormal floats). The lag relaxes at |v_l| / sigma, which
    bounds a stable substep: a rover takes more substeps in a control period where its
    fastest wheel's contact speed w = |(u - r y, v + r x)| at the start of the period asks
    for them, the fewest n with w (control_dt / n) / sigma <= 1.25 (at most those for
    w = 20 max_wheel_speed), so any wheel-speed limit integrates stably at the default
    substeps (with the defaults only past w = 5 m/s). Drive forces are saturated on every
    wheel the same way: at mu_x F_z (friction), at max_drive_power / |v_l| when motoring
    (power), and tapered to zero between 1.0 and 1.1 max_wheel_speed; rolling resistance
    f_r F_z tanh(v_l / 0.01 m/s) opposes the wheel speed.

    ``integrator="etdrk4"`` integrates each slip by the exponential fourth-order
    Runge-Kutta method of ``rover_gym.physics.integrators.etdrk4_step`` instead: its relaxation
    ds/dt = -|v_l| s / sigma + ..., with |v_l| taken at each substep's start, exactly, the
    rest of the state as RK4 does, so the lag is stable at any wheel speed and a period
    always takes ``substeps``. It keeps every steady state and the standstill; the tire's
    spring still needs substeps of about 25 ms or less. ``python -m benchmarks.integrators``
    compares the two: about as accurate at the default substeps, where the exponential
    step costs a little more, and at a 10 m/s wheel-speed limit it needs no extra substeps.

    ## Derived parameters

    ``env.unwrapped.params`` (``rover_gym.envs.params.EnvParams``, frozen) holds what the
    env derives from its arguments, each computed in one place: the action scales
    (``max_drive_force``, ``max_differential_force``, ``max_steer_angle``), ``control_dt``,
    ``substeps``, ``substep``, ``max_substeps`` (the most a period takes at fast wheels),
    ``max_steer_step`` (``max_steer_rate`` control_dt), the motor power ``max_drive_power``
    (its default filled in), ``max_wheel_speed``, ``rolling_resistance`` and
    ``relaxation_length``. The reference controllers read their scales and period from it;
    the vector env has the same attribute, the SB3 batch env ``get_attr("params")``.

    ## Version History

    - v0: initial release.
"""


class ActionScales:
    """The physical scales of the actions, read from ``self.core`` (single and vector env)."""

    core: RoverCore

    @property
    def max_drive_force(self) -> float:
        """Drive force per wheel (N) at action[0] = 1: mu_x F_z on flat ground."""
        return self.core.max_drive_force

    @property
    def params(self):
        """The numbers derived from the configuration: action scales, control period,
        substeps, steer limit per period, motor power
        (:class:`~rover_gym.envs.params.EnvParams`)."""
        return self.core.params

    @property
    def max_differential_force(self) -> float:
        """Differential force dF_x per wheel (N) at action[1] = 1 (slip steering)."""
        return self.core.max_differential_force

    @property
    def max_steer_angle(self) -> float:
        """Control angle delta (rad) at a steering action of 1 (conventional steering)."""
        return self.core.max_steer_angle

    @property
    def observation_layout(self):
        """The observation's elements: names, scaling, units (:class:`~rover_gym.envs.layout.ObservationLayout`)."""
        return self.core.obs_layout

    @property
    def action_layout(self):
        """The action's elements: names and physical scales (:class:`~rover_gym.envs.layout.ActionLayout`)."""
        return self.core.action_layout

    @property
    def observation_names(self) -> list[str]:
        """The observation elements' names, in order."""
        return list(self.core.obs_layout.names)


class RoverEnv(ActionScales, gym.Env):
    """A rover following a reference path (base class; use the registered ids)."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    def __init__(self, steering: str = "slip", **kwargs):
        self.cfg = build_config(steering, kwargs)
        self.core = RoverCore(self.cfg, 1)
        self.render_mode = self.cfg.render_mode
        self.metadata = dict(self.metadata, render_fps=int(round(1.0 / self.cfg.control_dt)))
        self.action_space = self.core.action_layout.space()
        self.observation_space = self.core.obs_layout.space()
        self._renderer = None
        self._last_info: dict = {}

    @property
    def vehicle(self):
        return self.cfg.vehicle

    @property
    def target_speed(self) -> float:
        """The episode's target speed (m/s): ``target_speed``, or the draw from
        ``target_speed_range``."""
        return float(self.core.target_speed[0])

    def episode_height_field(self):
        """The :class:`~rover_gym.terrain.heightfield.HeightField` under this episode: the
        ``height_field``, or the episode's map of generated terrain (a view of the pool's
        heights); None on the planar ground of ``slope_deg``."""
        return self.core.height_field(0)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.core.rngs[0] = self.np_random
        self.core.reset_row(0, options)
        obs = self.core.observe([0])[0]
        self._last_info = {
            "state": self.core.y[0, :6].copy(),
            "success": False,
            "sim_unstable": False,
            "immobilised": False,
            "off_map": False,
            "slope": float(self.core.slope[0]),
            "target_speed": self.target_speed,
            "path_length": self.core.path_length(0),
        }
        if self.render_mode == "human":
            self.render()
        return obs, dict(self._last_info)

    def step(self, action):
        obs, reward, terminated, truncated, self._last_info = self.core.step_one(action)
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, truncated, self._last_info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode to gym.make")
            return None

        if self._renderer is None:
            self._renderer = Renderer(self.cfg, mode=self.render_mode)
        frame = self._renderer.draw(self.core, 0, self._last_info)
        return frame if self.render_mode == "rgb_array" else None

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state


def env_class(env_id: str) -> type[RoverEnv]:
    """The rover env class a registered id's entry point names; ValueError for an id that
    is not a rover env."""

    try:
        entry = gym.spec(env_id).entry_point
    except gym.error.Error as exc:
        raise ValueError(f"unknown env id {env_id!r}: {exc}") from None
    module, _, name = entry.partition(":") if isinstance(entry, str) else ("", "", "")
    cls = getattr(importlib.import_module(module), name, None) if module else entry
    if (
        not (isinstance(cls, type) and issubclass(cls, RoverEnv))
        or getattr(cls, "steering", None) is None
    ):
        raise ValueError(f"{env_id!r} is not a rover_gym env")
    return cls


def steering_of(env_id: str) -> str:
    """The steering mode (``"slip"`` or ``"conventional"``) of a registered rover id, from
    the class its registration names; ValueError for an id that is not a rover env."""
    return env_class(env_id).steering


class SlipSteerRoverEnv(RoverEnv):
    __doc__ = (
        """Slip-steered rover (no steering mechanism) following a path (Genta 2010, section 4).

    ## Description

    The paper's rigid multi-wheel rover (6-wheel Mars rover by default) with unsteered wheels
    turns by differential drive forces: left wheels F_x - dF_x, right wheels F_x + dF_x
    (eq. 44), so a positive dF_x turns left. The task is to follow a reference path at a
    target speed; ``SlipSteerRoverSlope-v0`` does it on a side slope (10 degrees by default).

    ## Action Space

    ``Box(-1, 1, (2,), float32)``: ``[drive, differential]``, scaled to the mean drive force
    F_x = drive * ``max_drive_force`` and the differential force dF_x = differential *
    ``max_differential_force`` (attributes of the unwrapped env, both mu_x F_z per wheel on
    flat ground: 67.9 N for the Mars rover, 160.4 N for the lunar buggy). Actions beyond
    [-1, 1] are clipped (a Box bound behaves exactly like the bound); NaN or inf raise
    ``ValueError`` naming the index.
"""
        + _DOC_COMMON
    )

    steering = "slip"

    def __init__(self, **kwargs):
        super().__init__("slip", **kwargs)


class ConventionalSteerRoverEnv(RoverEnv):
    __doc__ = (
        """Conventionally steered rover (independent Ackermann steering) following a path
    (Genta 2010, sections 2-3).

    ## Description

    Every wheel is steered by the Ackermann law (eq. 6) from the monotrack control angles
    delta_1 (front) and delta_n (rear). The default ``steer_mode="ackermann"`` is the
    minimum-radius law delta_n = -delta_1 (eq. 34); ``"two_angle"`` commands both angles;
    ``"front"`` steers the front axle only (eq. 6 with delta_n = 0, other axles straight).
    ``ConventionalSteerRoverSlope-v0`` runs on a side slope.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``: ``[drive, steer]`` with every wheel's drive force
    drive * ``max_drive_force`` and delta_1 = steer * ``max_steer_angle`` (30 degrees by
    default); with ``steer_mode="two_angle"``, ``Box(-1, 1, (3,))``:
    ``[drive, delta_front, delta_rear]``. An optional steering rate limit
    ``max_steer_rate`` (rad/s) moves the control angles towards the command once per
    control period. Actions beyond [-1, 1] are clipped; NaN or inf raise ``ValueError``.

    The observation ends with the current control angles delta_1, delta_n / max_steer_angle.
"""
        + _DOC_COMMON
    )

    steering = "conventional"

    def __init__(self, **kwargs):
        super().__init__("conventional", **kwargs)
