"""Compile every kernel the documented entry points use, ahead: ``python -m rover_gym.warmup``
(installed as ``rover-warmup``).

numba compiles the package's functions at their first use on a machine and caches them on
disk; from a cold cache the first env step waits for the whole kernel (about a minute on 2
cores, :mod:`rover_gym.compiling` says so on stderr). This command does that once, and
``make setup`` runs it, so that ``make train`` and ``make test`` start warm. A second run
loads everything from the cache in seconds. Each part prints its seconds as it ends:

- the single env's step and reset (``gym.make``; every registered id and both vehicles
  share this one kernel: its arrays have the same types);
- a vector env large enough to step on threads (``gym.make_vec``; the same step, the resets
  after it, and the reset of its rows), which the SB3 batch env shares;
- the rollouts of a model-predictive controller (``rover_gym.envs.rollout.Rollouts``);
- the step and the rollouts with ``integrator="etdrk4"`` (the exponential integrator's
  code is compiled apart, only for the envs that use it);
- the single env, the vector env and the rollouts on soft soil (``terrain=``, a soil: the
  soil's wheels are compiled apart too, for every soil alike);
- the steady-state solvers of both steering modes, on firm ground and on soil;
- the physics library's batched functions (equations of motion with and without the tire
  lag, tire law, drive limits, steering laws, path errors).
"""

from __future__ import annotations

import sys
import time

import gymnasium as gym
import numpy as np

from . import compiling, tasks
from .analysis import steady_state
from .commands.cli import ArgumentParser
from .envs._compiled import PARALLEL_MIN_ENVS
from .envs.rollout import Rollouts
from .physics import drives, dynamics, steering, tires
from .physics.vehicles import MER

__all__ = ["PARTS", "main", "warm_up"]


def _single_env(**kwargs) -> None:
    env = gym.make("SlipSteerRover-v0", **kwargs)
    env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape, np.float32))
    env.close()


def _vector_env(**kwargs) -> None:
    vec = gym.make_vec(
        "SlipSteerRover-v0",
        num_envs=PARALLEL_MIN_ENVS,
        vectorization_mode="vector_entry_point",
        **kwargs,
    )
    vec.reset(seed=0)
    vec.step(np.zeros(vec.action_space.shape, np.float32))
    vec.close()


def _rollouts(**kwargs) -> None:
    env = gym.make("SlipSteerRover-v0", **kwargs)
    env.reset(seed=0)
    rollouts = Rollouts(env, 4)
    rollouts.load(env.unwrapped.core)
    rollouts.run(np.zeros((4, 3, env.action_space.shape[0])))
    env.close()


def _exponential() -> None:
    _single_env(integrator="etdrk4")
    _rollouts(integrator="etdrk4")


def _soil() -> None:
    _single_env(terrain="lunar_nominal")
    _vector_env(terrain="lunar_nominal")
    _rollouts(terrain="lunar_nominal")


def _steady_state() -> None:
    steady_state.dynamic_steady_state("mer", 20.0, 0.5)
    steady_state.slip_steady_state("mer", 20.0, 0.5)
    # the soil's wheels take their own signatures of the forces (the certificate and the
    # controllers' tables on soil)
    steady_state.slip_steady_state("mer", 20.0, 0.5, terrain="lunar_nominal")


def _physics() -> None:
    state = np.array([0.0, 0.0, 0.1, 0.5, 0.01, 0.02])
    wheels = np.zeros(MER.n_wheels)
    dynamics.derivatives(MER, state, wheels, wheels + 10.0)
    dynamics.relaxed_derivatives(MER, state, wheels, wheels, wheels + 10.0)
    dynamics.wheel_forces(MER, state, wheels, wheels + 10.0)
    dynamics.relaxed_wheel_forces(MER, state, wheels, wheels, wheels + 10.0)
    dynamics.slip_limit(MER, np.full(MER.n_wheels, 500.0))
    tires.lateral_force(0.05, 500.0, 0.8, 20000.0)
    tires.aligning_moment(0.05, 500.0, 0.8, 20000.0, 0.01, 0.1)
    tires.combined_lateral_force(0.05, 10.0, 500.0, 0.8, 0.6, 20000.0)
    drives.drive_forces(10.0, 0.5, 500.0, 0.6, drives.DriveLimits(100.0, 1.0))
    steering.ackermann_angles(MER, 0.1, -0.1)
    steering.slip_drive_forces(MER, 10.0, 5.0)
    paths = tasks.PathBatch.stack([tasks.circle()])
    tasks.path_errors(paths, state[None, :], np.zeros(1, dtype=np.int64))


# (label, function): what warm_up runs, in this order
PARTS = (
    ("single env step", _single_env),
    ("vector env step on threads", _vector_env),
    ("rollouts (model-predictive control)", _rollouts),
    ("etdrk4 single env and rollouts", _exponential),
    ("soft soil: single, vector, rollouts", _soil),
    ("steady-state solvers", _steady_state),
    ("physics library", _physics),
)


def warm_up(report=None) -> dict[str, float]:
    """Run every part of :data:`PARTS`; ``report(label, seconds)`` after each. Returns the
    seconds of each part by label."""
    out = {}
    for label, part in PARTS:
        start = time.perf_counter()
        with compiling.in_process():  # not in the background: the compile is the point
            part()
        out[label] = time.perf_counter() - start
        if report is not None:
            report(label, out[label])
    return out


def main(argv=None) -> int:
    parser = ArgumentParser(prog="python -m rover_gym.warmup", description=__doc__)
    parser.add_argument("--quiet", action="store_true", help="print nothing")
    args = parser.parse_args(argv)

    def report(label, seconds):
        if not args.quiet:
            print(f"  {label:<40} {seconds:6.1f} s", flush=True)

    notice = compiling.install_notice()
    if notice is not None:  # this command says what it compiles itself
        notice.shown = True
    if not args.quiet:
        print("rover_gym: compiling (or loading from numba's cache) every kernel", flush=True)
    seconds = warm_up(report)
    if not args.quiet:
        print(f"  {'total':<40} {sum(seconds.values()):6.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
