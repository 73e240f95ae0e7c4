"""How stiff the rover is, and whether another integrator needs fewer evaluations:
``python -m benchmarks.integrators``.

The environments integrate eq. 27 with the tire lag (docs/model.md, "What the simulator
adds to the paper") by RK4 at 4 substeps per 0.1 s control period. The Performance issue
asks for an integrator that needs fewer substeps for the same accuracy. Two measurements,
on the environment's continuous-time model as the physics library gives it
(:func:`rover_gym.physics.dynamics.relaxed_rhs` with the env's drive limits: the right-hand side the
env kernel integrates):

(a) stiffness: the eigenvalues of the Jacobian of the right-hand side with respect to the
    body velocities and the transient slips [u, v, r, s_1..s_2n] (central differences), at
    straight running and in a slip-steered turn at several speeds; the largest |lambda|
    times the substep of 1 to 4 substeps, against RK4's stability bound on the negative
    real axis (2.785): an explicit method's substep must stay under it at every speed.
(b) accuracy per cost: RK4, two three-stage third-order methods (Kutta's and Heun's), the
    exponential RK4 of Cox and Matthews with the tire lag's relaxation of each slip as its
    exact linear part (:func:`rover_gym.physics.integrators.etdrk4_step`, the env's
    ``integrator="etdrk4"``), and two linearly implicit, L-stable methods, the two-stage
    Rosenbrock W-method ROS2 and the four-stage third-order ROS34PW2
    (:mod:`rover_gym.physics.integrators`), at 1 to 5 substeps:
    right-hand-side evaluations per control period, and the position error
    after two 20 s drives against a tight-tolerance reference (``scipy.integrate.solve_ivp``,
    DOP853, rtol 1e-11, atol 1e-12, restarted at every control period, where the action
    changes): the smooth drive of ``benchmarks.throughput`` (f) and a drive of uniformly
    random actions. The implicit methods run with the exact Jacobian (central
    differences): the accuracy the method itself allows; the Jacobian and its
    factorisation are not counted among the evaluations.
(c) stability at the top wheel speed: full drive from rest for 10 s with the wheel-speed
    limit raised to 10 m/s, the last 2 s turning (drive 0.5, differential 0.5), each method
    at 4 substeps, and the env itself at its default substeps with each of its integrators
    (RK4 adds the substeps the tire lag's stability asks for where the wheels are fast,
    the exponential method none): the speed reached, the error of the velocities against
    the reference, and the env's substeps per period.
(d) cost: one step of a single env (unwrapped) from the state of (c)'s drive after 8 s,
    turning, at the default wheel-speed limit and at 10 m/s, with each env integrator:
    the median time (repeats in turn) and the substeps the state takes.

Prints a table; ``--json PATH`` writes the numbers.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from scipy.integrate import solve_ivp

import rover_gym  # noqa: F401
from benchmarks.throughput import drive_actions, interleaved_medians
from rover_gym.commands.cli import ArgumentParser, table_to
from rover_gym.envs import kernels
from rover_gym.envs.config import EnvConfig
from rover_gym.envs.layout import INTEGRATORS, Rover
from rover_gym.files import write_json
from rover_gym.physics import dynamics, integrators, steering

RK4_REAL_BOUND = 2.785  # RK4's stability interval on the negative real axis: [-2.785, 0]
METHODS = {
    "rk4": (integrators.rk4_step, 4),
    "kutta3": (integrators.kutta3_step, 3),
    "heun3": (integrators.heun3_step, 3),
    # exponential: the tire lag's relaxation of each slip (dynamics.relaxed_lag_rates) exact
    "etdrk4": (integrators.etdrk4_step, 4),
    # linearly implicit, with the Jacobian of the model (central differences)
    "ros2": (None, 2),  # integrators.ros2_step
    "ros34pw2": (None, 4),  # integrators.rosenbrock_step with integrators.ROS34PW2
}
SUBSTEPS = {"rk4": (3, 4, 5), "kutta3": (3, 4, 5), "heun3": (3, 4, 5), "etdrk4": (2, 3, 4),
            "ros2": (1, 2, 4), "ros34pw2": (1, 2, 4)}  # fmt: skip
TOP_WHEEL_SPEED = 10.0  # m/s: the bar for the wheel-speed limit


def jacobian(f, y, command) -> np.ndarray:
    """d f / d y (d, d) by central differences (steps 1e-6 max(1, |y_j|))."""
    jac = np.empty((y.size, y.size))
    for j in range(y.size):
        e = 1e-6 * max(1.0, abs(y[j]))
        plus, minus = y.copy(), y.copy()
        plus[j] += e
        minus[j] -= e
        jac[:, j] = (f(plus, command) - f(minus, command)) / (2 * e)
    return jac


def _stepper(method: str, f, rates):
    """step(y, command, h) of ``method`` on the right-hand side f (``rates(y, command)``:
    the linear part of the exponential method)."""
    if method == "etdrk4":
        return lambda y, command, h: integrators.etdrk4_step(f, rates, y, command, h)
    if method in ("ros2", "ros34pw2"):
        solve = integrators.dense_w_solve(lambda y, command: jacobian(f, y, command))
        if method == "ros2":
            return lambda y, command, h: integrators.ros2_step(f, solve, y, command, h)
        return lambda y, command, h: integrators.rosenbrock_step(f, solve, y, command, h)
    step = METHODS[method][0]
    return lambda y, command, h: step(f, y, command, h)


def _reference_period(f, y, command, dt):
    sol = solve_ivp(lambda t, z: f(z, command), (0.0, dt), y, method="DOP853", rtol=1e-11,
                    atol=1e-12)  # fmt: skip
    if not sol.success:
        raise RuntimeError(f"the reference integration failed: {sol.message}")
    return sol.y[:, -1]


def _env(**kwargs):
    """SlipSteerRover-v0 (unwrapped) on a long straight path it does not leave."""

    return gym.make(
        "SlipSteerRover-v0", task="straight", path_length=200.0, max_cross_track=50.0, **kwargs
    ).unwrapped


def model(env):
    """``(f, commands)`` of rover 0 of ``env``: ``f(y, command)``, the right-hand side of its
    integrated state (:func:`rover_gym.physics.dynamics.relaxed_rhs` with its vehicle, slope, tire
    lag and drive limits), and ``commands(action)``, the wheel forces of a slip-steering
    action (eq. 44) held over a control period. ``f.rates(y, command)`` is its linear part
    for the exponential method (:func:`rover_gym.physics.dynamics.relaxed_lag_rates`)."""
    core, cfg = env.core, env.cfg
    vehicle, slope = core.vehicles[0], float(core.slope[0])
    damping, limits = float(core.table[0, Rover.LAG_DAMPING]), core.drive_limits

    def f(y, command):
        return dynamics.relaxed_rhs(
            vehicle, y, 0.0, command, slope, cfg.interaction, cfg.relaxation_length, damping,
            limits,
        )  # fmt: skip

    def rates(y, command):
        return dynamics.relaxed_lag_rates(vehicle, y, 0.0, cfg.relaxation_length)

    f.rates = rates

    def commands(action):
        action = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
        return steering.slip_drive_forces(
            vehicle, action[0] * env.max_drive_force, action[1] * env.max_differential_force
        )

    return f, commands


def random_actions(seed: int = 1, steps: int = 200) -> np.ndarray:
    """The random-action drive: ``steps`` actions uniform in [-1, 1]^2, a new one every
    control period."""
    return np.random.default_rng(seed).uniform(-1.0, 1.0, size=(steps, 2)).astype(np.float32)


def drive(method: str, substeps: int, actions: np.ndarray, env=None,
          initial_speed: float = 0.5) -> np.ndarray:  # fmt: skip
    """Final state of a drive (from ``initial_speed`` along the path) integrated with
    ``method`` at ``substeps`` per control period, each action held over its period;
    ``method`` "reference" is the tight-tolerance solve_ivp solution."""
    env = _env() if env is None else env
    env.reset(seed=0, options={"initial_state": [0.0, 0.0, 0.0, initial_speed, 0.0, 0.0]})
    f, commands = model(env)
    y = env.core.y[0].copy()
    dt = env.cfg.control_dt
    h = dt / substeps
    step = None if method == "reference" else _stepper(method, f, f.rates)
    with np.errstate(all="ignore"):
        for action in actions:
            command = commands(action)
            if step is None:
                y = _reference_period(f, y, command, dt)
                continue
            for _ in range(substeps):
                y = step(y, command, h)
    return y


def accuracy(drives=None) -> dict:
    """(b): per drive, method and substep count, evaluations per period and the 20 s
    position error (m) against the solve_ivp reference."""

    drives = drives or {"smooth": drive_actions(), "random": random_actions()}
    out = {}
    for label, actions in drives.items():
        reference = drive("reference", 1, actions)[:2]
        for name, (_, stages) in METHODS.items():
            for substeps in SUBSTEPS[name]:
                end = drive(name, substeps, actions)[:2]
                row = out.setdefault(f"{name}@{substeps}", {"evaluations": stages * substeps})
                error = float(np.hypot(*(end - reference)))
                row[f"error_{label}_m"] = error if np.isfinite(error) else float("inf")
    return out


def _drive_env(max_wheel_speed: float, integrator: str = "rk4"):
    """SlipSteerRover-v0 (unwrapped) at a wheel-speed limit and integrator, on a straight
    path long enough for (c)'s drive."""

    return gym.make(
        "SlipSteerRover-v0", task="straight", path_length=400.0, max_cross_track=50.0,
        max_wheel_speed=max_wheel_speed, integrator=integrator,
    ).unwrapped  # fmt: skip


def _substeps(env) -> int:
    """The substeps the env's rover 0 takes in its next control period (kernels.substeps_of)."""
    y = env.core.y[0]
    return int(kernels.substeps_of(y[3], y[4], y[5], env.core.geom, env.core.cfg_floats,
                                   env.core.cfg_ints))  # fmt: skip


def top_speed(seconds: float = 10.0, substeps: int = 4) -> dict:
    """(c): per method at ``substeps``, full drive from rest with the wheel-speed limit at
    :data:`TOP_WHEEL_SPEED`, the last 2 s turning (drive and differential 0.5): the speed
    after ``seconds`` and the largest error of u (m/s), v (m/s), r (rad/s) against the
    solve_ivp reference (inf where the integration diverged)."""
    # the drives integrate the env's model here; then the env itself steps at that limit
    # and its default substeps with each of its integrators (with RK4 the kernel adds those
    # the lag's stability asks for where the wheels are fast: kernels.substeps_of)
    own = _drive_env(TOP_WHEEL_SPEED)
    actions = np.tile(np.array([1.0, 0.0], dtype=np.float32), (int(seconds * 10), 1))
    actions[-20:] = (0.5, 0.5)  # then 2 s of a turn: the lag's transients excited
    out, reference = {}, None
    ends = {name: drive(name, 1 if name == "reference" else substeps, actions, own, 0.0)
            for name in ("reference", *METHODS)}  # fmt: skip
    substeps_taken = {}
    for integrator in INTEGRATORS:
        env = _drive_env(TOP_WHEEL_SPEED, integrator)
        env.reset(seed=0, options={"initial_state": [0.0] * 6})
        periods = 0
        for action in actions:
            periods += _substeps(env)
            env.step(action)
        name = f"env {integrator}"
        ends[name] = env.core.y[0].copy()
        substeps_taken[name] = periods / len(actions)
    for name, y in ends.items():
        reference = y if reference is None else reference
        finite = bool(np.all(np.isfinite(y)))
        out[name] = {
            "speed": float(np.hypot(y[3], y[4])) if finite else float("nan"),
            "velocity_error": float(np.max(np.abs(y[3:6] - reference[3:6]))) if finite
            else float("inf"),
        }  # fmt: skip
    for name, mean in substeps_taken.items():
        out[name]["mean_substeps"] = mean
    return out


def step_costs(repeats: int = 15, number: int = 200) -> dict:
    """(d): per wheel-speed limit (the default and :data:`TOP_WHEEL_SPEED`) and env
    integrator, the median time of one step of a single env (unwrapped) from the state that
    (c)'s full drive reaches in 8 s, turning (drive and differential 0.5), with the
    substeps that state takes, keyed ``"<limit> m/s <integrator>"``, each with its
    ``wheel_speed_limit`` (m/s); the repeats taken in turn."""

    runners, substeps = {}, {}
    turn = np.array([0.5, 0.5], dtype=np.float32)
    for limit in (EnvConfig.max_wheel_speed, TOP_WHEEL_SPEED):
        for integrator in INTEGRATORS:
            env = _drive_env(limit, integrator)
            env.reset(seed=0, options={"initial_state": [0.0] * 6})
            for _ in range(80):
                env.step(np.array([1.0, 0.0], dtype=np.float32))
            saved = env.core.y.copy()

            def run(count, env=env, saved=saved):
                for _ in range(count):
                    env.core.y[:] = saved
                    env.step(turn)

            key = (limit, integrator)
            runners[key] = run
            substeps[key] = _substeps(env)
    times = interleaved_medians(runners, dict.fromkeys(runners, number), repeats)
    return {
        f"{limit:g} m/s {integrator}": {"wheel_speed_limit": float(limit),
                                        "step_s": times[(limit, integrator)],
                                        "substeps": substeps[(limit, integrator)]}
        for limit, integrator in runners
    }  # fmt: skip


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
    print("(b) 20 s drives: evaluations of the right-hand side per 0.1 s, position error vs")
    print("    solve_ivp (DOP853, rtol 1e-11); ros* with the exact Jacobian, not counted")
    print(f"    {'method':<10} {'evals':>5} {'smooth':>12} {'random':>12}")
    for name, row in acc.items():
        errors = "".join(f"{row[k] * 1e3:>9.2f} mm" for k in ("error_smooth_m", "error_random_m"))
        print(f"    {name:<10} {row['evaluations']:>5} {errors}")
    top = top_speed()
    print(f"(c) full drive from rest, wheel-speed limit {TOP_WHEEL_SPEED:g} m/s, 8 s straight and")
    print("    2 s turning (drive and differential 0.5), 4 substeps (the env: its default")
    print("    4, with rk4 more where the wheels are fast): the speed reached")
    for name, row in top.items():
        extra = f", {row['mean_substeps']:.2f} substeps a period" if "mean_substeps" in row else ""
        print(f"    {name:<14} {row['speed']:6.2f} m/s, velocity error "
              f"{row['velocity_error']:.2e}{extra}")  # fmt: skip
    costs = step_costs()
    print("(d) one step of a single env (unwrapped) turning at the speed (c)'s drive reaches")
    print("    in 8 s, per wheel-speed limit and integrator: median time, substeps taken")
    base = {}
    for name, row in costs.items():  # each against the first integrator at its limit
        base.setdefault(row["wheel_speed_limit"], row["step_s"])
        ratio = row["step_s"] / base[row["wheel_speed_limit"]]
        print(f"    {name:<18} {row['step_s'] * 1e6:7.1f} us  {ratio:5.2f}x"
              f"  {row['substeps']} substeps")  # fmt: skip
    if args.json:
        write_json(args.json, {"stiffness": stiff, "accuracy": acc, "top_speed": top,
                               "step_costs": costs})  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
