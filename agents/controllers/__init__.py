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
  lateral-yaw model with the path errors and an integral, plus the steady-state feedforward
  (and, slip steering on soil, the LQ-optimal preview of the curvature ahead).
- :class:`MPPIController`: model predictive path integral control on the env's own compiled
  step from the simulator's full state: *privileged* (:attr:`Controller.privileged`), the
  model-predictive bound of the benchmark, not one of the fair competitors.

A speed loop (PI on the speed error, with rolling-resistance and slope feedforward) sets the
drive action of all of them but ``mppi``. Controller state (the loop integrators) is carried
per env in the returned ``state`` array and also kept internally, so
``action, _ = c.predict(obs)`` in a loop works too; ``episode_start`` (or :meth:`reset`)
clears it.
"""

from .base import Controller
from .breakaway import BreakawayTurn
from .feedforward import LinearFeedforward, PureLinearFeedforward, SteadyStateFeedforward
from .kinematic import KinematicAckermann
from .lqr import (
    SOIL_LOW_SPEED,
    SOIL_SLIP_HOLD_SPEED,
    SOIL_SLIP_INTEGRAL_LIMIT,
    SOIL_STEER_FILTER,
    LQRController,
    discrete_lqr,
    filtered_input,
    preview_gains,
    riccati,
    sampled_model,
    zero_order_hold,
)
from .mppi import MPPIController
from .pid import PIDController
from .registry import CONTROLLERS, controllers_for, make_controller

__all__ = [
    "Controller",
    "KinematicAckermann",
    "LinearFeedforward",
    "SteadyStateFeedforward",
    "PIDController",
    "LQRController",
    "MPPIController",
    "BreakawayTurn",
    "PureLinearFeedforward",
    "CONTROLLERS",
    "make_controller",
    "controllers_for",
    "discrete_lqr",
    "zero_order_hold",
    "filtered_input",
    "sampled_model",
    "SOIL_STEER_FILTER",
    "SOIL_LOW_SPEED",
    "SOIL_SLIP_HOLD_SPEED",
    "SOIL_SLIP_INTEGRAL_LIMIT",
    "preview_gains",
    "riccati",
]
