"""How stiff the rover is, and whether another explicit integrator needs fewer evaluations:
``python -m benchmarks.integrators``.

The environments integrate eq. 27 with the tire lag (docs/model.md, "What the simulator
adds to the paper") by RK4 at 4 substeps per 0.1 s control period. The Performance issue
asks for an integrator that needs fewer substeps for the same accuracy. Two measurements,
on the environment's continuous-time model as the physics library gives it
(:func:`rover_gym.dynamics.relaxed_rhs` with the env's drive limits: the right-hand side the
env kernel integrates):

(a) stiffness: the eigenvalues of the Jacobian of the right-hand side with respect to the
    body velocities and the transient slips [u, v, r, s_1..s_2n] (central differences), at
    straight running and in a slip-steered turn at several speeds; the largest |lambda|
    times the substep of 1 to 4 substeps, against RK4's stability bound on the negative
    real axis (2.785): an explicit method's substep must stay under it at every speed.
(b) accuracy per cost: RK4 and two three-stage third-order methods (Kutta's and Heun's,
    :mod:`rover_gym.integrators`) at 3 to 5 substeps: right-hand-side evaluations per
    control period, and the position error after the 20 s drive of
    ``benchmarks.throughput`` (f) against RK4 at 80 substeps.

Prints a table; ``--json PATH`` writes the numbers.
"""

from __future__ import annotations

import numpy as np

from rover_gym import dynamics, integrators, steering
from rover_gym._cli import ArgumentParser, table_to
from rover_gym._io import write_json
from rover_gym.envs.layout import Rover

RK4_REAL_BOUND = 2.785  # RK4's stability interval on the negative real axis: [-2.785, 0]
METHODS = {
    "rk4": (integrators.rk4_step, 4),
    "kutta3": (integrators.kutta3_step, 3),
    "heun3": (integrators.heun3_step, 3),
}


def _env(**kwargs):
    """SlipSteerRover-v0 (unwrapped) on a long straight path it does not leave."""
    import gymnasium as gym

    import rover_gym  # noqa: F401

    return gym.make(
        "SlipSteerRover-v0", task="straight", path_length=200.0, max_cross_track=50.0, **kwargs
    ).unwrapped


def model(env):
    """``(f, commands)`` of rover 0 of ``env``: ``f(y, command)``, the right-hand side of its
    integrated state (:func:`rover_gym.dynamics.relaxed_rhs` with its vehicle, slope, tire
    lag and drive limits), and ``commands(action)``, the wheel forces of a slip-steering
    action (eq. 44) held over a control period."""
    core, cfg = env.core, env.cfg
    vehicle, slope = core.vehicles[0], float(core.slope[0])
    damping, limits = float(core.table[0, Rover.LAG_DAMPING]), core.drive_limits

    def f(y, command):
        return dynamics.relaxed_rhs(
            vehicle, y, 0.0, command, slope, cfg.interaction, cfg.relaxation_length, damping,
            limits,
        )  # fmt: skip

    def commands(action):
        action = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
        return steering.slip_drive_forces(
            vehicle, action[0] * env.max_drive_force, action[1] * env.max_differential_force
        )

    return f, commands


def drive(method: str, substeps: int, actions: np.ndarray) -> np.ndarray:
    """Final state of the accuracy drive (from 0.5 m/s along the path) integrated with
    ``method`` at ``substeps`` per control period, each action held over its period."""
    stepper = METHODS[method][0]
    env = _env()
    env.reset(seed=0, options={"initial_state": [0.0, 0.0, 0.0, 0.5, 0.0, 0.0]})
    f, commands = model(env)
    y = env.core.y[0].copy()
    h = env.cfg.control_dt / substeps
    with np.errstate(all="ignore"):
        for action in actions:
            command = commands(action)
            for _ in range(substeps):
                y = stepper(f, y, command, h)
    return y


def accuracy(counts=(3, 4, 5)) -> dict:
    """(b): per method and substep count, evaluations per period and the 20 s position
    error (m) against RK4 at 80 substeps."""
    from benchmarks.throughput import drive_actions

    actions = drive_actions()
    reference = drive("rk4", 80, actions)[:2]
    out = {}
    for name, (_, stages) in METHODS.items():
        for substeps in counts:
            end = drive(name, substeps, actions)[:2]
            out[f"{name}@{substeps}"] = {
                "evaluations": stages * substeps,
                "error_20s_m": float(np.hypot(*(end - reference))),
            }
    return out


def stiffness(speeds=(0.3, 1.0, 2.0, 3.0), differentials=(0.0, 0.5)) -> list[dict]:
    """(a): for each speed and differential action, the speed reached after 1 s of it (from
    that speed, drive command 0), the eigenvalues of largest modulus of d(rhs)/d[u, v, r, s]
    and the largest |lambda| times the substep for 1 to 4 substeps."""
    rows = []
    for speed in speeds:
        for differential in differentials:
            env = _env()
            env.reset(seed=0, options={"initial_state": [0.0, 0.0, 0.0, speed, 0.0, 0.0]})
            action = np.array([0.0, differential], dtype=np.float32)
            for _ in range(10):  # 1 s: the slips settle, the turn starts
                env.step(action)
            f, commands = model(env)
            command = commands(action)
            y = env.core.y[0].copy()
            idx = np.arange(3, 6 + env.core.n_wheels)
            jac = np.empty((idx.size, idx.size))
            for k, j in enumerate(idx):
                e = 1e-6 * max(1.0, abs(y[j]))
                plus, minus = y.copy(), y.copy()
                plus[j] += e
                minus[j] -= e
                jac[:, k] = (f(plus, command)[idx] - f(minus, command)[idx]) / (2 * e)
            lam = np.linalg.eigvals(jac)
            biggest = float(np.abs(lam).max())
            rows.append(
                {
                    "speed": float(np.hypot(y[3], y[4])),
                    "differential": differential,
                    "yaw_rate": float(y[5]),
                    "max_abs_lambda": biggest,
                    "slowest_real_part": float(lam.real.max()),
                    "h_lambda": {s: biggest * env.cfg.control_dt / s for s in (1, 2, 3, 4)},
                }
            )
    return rows


def main(argv=None) -> int:
    parser = ArgumentParser(prog="python -m benchmarks.integrators", description=__doc__)
    parser.add_argument("--json", default=None)
    parser.add_argument(
        "--table", default=None, metavar="MD",
        help="also write the printed table to MD (a code block, for the documentation)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    parser.check_output_file("--json", args.json)
    parser.check_output_file("--table", args.table)
    with table_to(args.table):
        return _run(args)


def _run(args) -> int:
    stiff = stiffness()
    print("(a) stiffness: largest |lambda| of d(rhs)/d[u, v, r, s], and h |lambda| per substeps")
    print(f"{'speed':>7} {'dF_x act':>8} {'r':>7} {'max|lam|':>9}   h|lam| at 1, 2, 3, 4 substeps")
    for row in stiff:
        scaled = "  ".join(
            f"{v:5.2f}{'*' if v > RK4_REAL_BOUND else ' '}" for v in row["h_lambda"].values()
        )
        print(
            f"{row['speed']:>5.2f} m/s {row['differential']:>6.1f} {row['yaw_rate']:>7.3f} "
            f"{row['max_abs_lambda']:>7.1f}/s   {scaled}"
        )
    print(f"    * beyond RK4's real-axis stability bound {RK4_REAL_BOUND}")
    acc = accuracy()
    print("(b) 20 s drive: evaluations of the right-hand side per 0.1 s, error vs RK4 x 80")
    for name, row in acc.items():
        error_mm = row["error_20s_m"] * 1e3
        print(f"    {name:<10} {row['evaluations']:>3} evaluations {error_mm:>8.2f} mm")
    if args.json:
        write_json(args.json, {"stiffness": stiff, "accuracy": acc})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
