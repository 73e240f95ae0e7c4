"""The env step: one compiled (numba, cached on disk) call that advances N rovers one
control period and computes everything the environments return.

Per rover: the drive commands (eq. 44, or eq. 6 with the minimum-radius law or two control
angles, and the steering rate limit), ``substeps`` RK4 steps (more where the rover's wheels
are fast enough for the tire lag's stability to ask for them: :func:`substeps_of`) of
:func:`rover_gym.physics.dynamics.relaxed_rhs` (eq. 27 with the tire lag, the drive limits and the
energies), the path errors, the reward terms, the observation and the info quantities. It is
written once: every formula is a scalar function of the physics library
(:mod:`rover_gym.physics.dynamics`, :mod:`rover_gym.physics.tires`, :mod:`rover_gym.physics.drives`,
:mod:`rover_gym.physics.steering`, :mod:`rover_gym.tasks`) inlined here; this module only arranges
them. Quantities constant over a control period (cos/sin of the steering angles, the loads
and what they fix) are computed once per period, which gives the same values.

Rovers go through in blocks of up to BLOCK: the per-rover work (commands, path errors,
reward, observation, info) one by one, the RK4 stages for the whole block at once with the
rover index innermost, so that from SIMD_MIN rovers on LLVM compiles the wheel-force loops
to SIMD code; a smaller block (a single env's one rover) takes each rover's wheels as the
SIMD lanes instead, SPREAD_LANES at a time. For that the elementary functions are
:mod:`rover_gym._vmath`'s (the C library's cannot be vectorised), on every path, so a rover
gets bitwise the same trajectory alone or in any block, and N single environments equal a
vector environment of N.

All functions use numpy's error model (a division by zero gives inf or NaN instead of
raising; it also lets LLVM drop the zero checks from the loops). With
``NUMBA_DISABLE_JIT=1`` the same functions run as Python, for a debugger.
"""

from .resets import (
    draw_episode,
    draw_row,
    observe_rows,
    reset_blocks,
    reset_rows,
    reset_slips,
    start_episode,
)
from .rollouts import rollout
from .step import first_nonfinite, step_serial, substeps_of

__all__ = [
    "draw_episode",
    "draw_row",
    "first_nonfinite",
    "observe_rows",
    "reset_blocks",
    "reset_rows",
    "reset_slips",
    "rollout",
    "start_episode",
    "step_serial",
    "substeps_of",
]
