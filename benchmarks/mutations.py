"""Does the test suite catch small plausible bugs? ``python -m benchmarks.mutations``.

Each mutation of :data:`MUTATIONS` changes one expression of the source (a sign, a constant,
an argument order), as an honest slip of the pen would. For each, the command copies the
checkout (the files git tracks or would track) into a temporary folder, applies the
mutation there and runs the tests that should catch it, or with ``--full`` the whole suite
that ``make test`` runs; the checkout itself is never touched. It prints, per mutation,
``caught`` with the first failing test or ``SURVIVED``, and exits 1 if any survived. A
mutation whose text is no longer in its file is an error (exit 2): the list is kept
applying to the current source by ``tests/test_mutations.py``.

Each copy compiles its kernels from a cold cache (the mutated file changes the cache's
fingerprint), so a mutation costs a minute or two; ``--only`` picks some by name.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from rover_gym.commands.cli import ArgumentParser

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Mutation:
    """One small bug: in ``path`` (relative to the checkout) the text ``old``, which must
    occur exactly once, becomes ``new``; ``tests`` are the test files (or node ids) that
    should catch it."""

    name: str
    path: str
    old: str
    new: str
    tests: tuple[str, ...]
    what: str


MUTATIONS = (
    Mutation(
        "slip-saturation-halved",
        "rover_gym/physics/dynamics.py",
        "SLIP_SATURATION = 14.0",
        "SLIP_SATURATION = 7.0",
        ("tests/test_tire_lag.py",),
        "the slip at which the tire lag's lateral force saturates, halved",
    ),
    Mutation(
        "certificate-bins-abs-curvature-on-slopes",
        "rover_gym/analysis/feasibility.py",
        "        kappa_key = kappa\n",
        "        kappa_key = np.abs(kappa)\n",
        ("tests/test_certificate.py", "tests/test_feasibility.py"),
        "the certificate bins |curvature| on slopes, so left and right turns merge",
    ),
    Mutation(
        "certificate-counts-unconverged-as-unstable",
        "rover_gym/analysis/feasibility.py",
        "unstable += not res.stable",
        "unstable += not res.converged",
        ("tests/test_certificate.py", "tests/test_feasibility.py"),
        "the certificate counts unstable points with `not res.converged`",
    ),
    Mutation(
        "aligning-decay-signed-alpha",
        "rover_gym/physics/tires.py",
        "    x = -c1 * abs_alpha\n",
        "    x = -c1 * alpha\n",
        ("tests/test_tires.py", "tests/test_dynamics.py"),
        "the aligning moment's decay takes alpha for |alpha|",
    ),
    Mutation(
        "du-dt-minus-v-r",
        "rover_gym/physics/dynamics.py",
        "(sum_x - weight_down * sin_h) / mass + v * r,",
        "(sum_x - weight_down * sin_h) / mass - v * r,",
        ("tests/test_dynamics.py",),
        "+v r turned -v r in du/dt (eq. 27)",
    ),
    Mutation(
        "lag-damping-without-sigma",
        "rover_gym/physics/dynamics.py",
        "damping_force = -damping * sigma * rate",
        "damping_force = -damping * rate",
        ("tests/test_tire_lag.py",),
        "the tire lag's damping force without its sigma",
    ),
    Mutation(
        "kernel-heading-speed-weights-swapped",
        "rover_gym/envs/kernels/rover.py",
        "cfg[Cfg.W_HEADING], cfg[Cfg.W_SPEED],",
        "cfg[Cfg.W_SPEED], cfg[Cfg.W_HEADING],",
        ("tests/test_kernels.py", "tests/test_rewards.py"),
        "the heading and speed reward weights swapped in the env kernel",
    ),
    Mutation(
        "slip-steady-state-plus-m-v-r",
        "rover_gym/analysis/steady_state/slip.py",
        "fx = (weight_down * sin_h - m * v * r) / n_w  # eq. 48",
        "fx = (weight_down * sin_h + m * v * r) / n_w  # eq. 48",
        ("tests/test_steady_state.py",),
        "-m v r turned +m v r in the slip steady state's longitudinal balance",
    ),
    Mutation(
        "lqr-turn-model-one-over-v",
        "agents/controllers/lqr.py",
        "[a_vr[1, 0] * v, a_vr[1, 1]]",
        "[a_vr[1, 0] / v, a_vr[1, 1]]",
        ("tests/test_agents.py",),
        "v turned 1/v in the lqr's turn model",
    ),
    Mutation(
        "kernel-substeps-floor",
        "rover_gym/envs/kernels/step.py",
        "max(base, int(math.ceil(needed)))",
        "max(base, int(math.floor(needed)))",
        ("tests/test_params.py", "tests/test_kernels.py"),
        "ceil turned floor in the kernel's substep rule",
    ),
    Mutation(
        "certificate-points-at-bin-centres",
        "rover_gym/analysis/feasibility.py",
        "h_bin = np.floor(heading / heading_step).astype(np.int64)",
        "h_bin = np.round(heading / heading_step).astype(np.int64)",
        ("tests/test_certificate.py",),
        "the certificate's heading bins centred on multiples of the step: halving the step "
        "no longer splits every bin",
    ),
    Mutation(
        "static-loads-front-and-rear-swapped",
        "rover_gym/physics/vehicles.py",
        "front = self.weight * self.b / self.wheelbase / 2.0",
        "front = self.weight * self.a / self.wheelbase / 2.0",
        ("tests/test_certificate.py",),
        "two-axle statics giving the front axle the rear's share",
    ),
    # the tire lag's transients (tests/test_tire_lag.py)
    Mutation(
        "lag-signed-wheel-speed",
        "rover_gym/physics/dynamics.py",
        "rate = (t_speed - abs(l_speed) * slip) / sigma  # tire lag",
        "rate = (t_speed - l_speed * slip) / sigma  # tire lag",
        ("tests/test_tire_lag.py",),
        "the lag relaxing at v_l for |v_l|: a reversing wheel's slip grows",
    ),
    Mutation(
        "lag-fade-linear",
        "rover_gym/physics/dynamics.py",
        "rate = rate * (fade * fade)",
        "rate = rate * fade",
        ("tests/test_tire_lag.py",),
        "the outward slip rate past the slip limit faded by (1 - x^2) for (1 - x^2)^2",
    ),
    Mutation(
        "lag-force-unclipped",
        "rover_gym/physics/dynamics.py",
        "lat = clip(lat + damping_force, -mu_fz, mu_fz)",
        "lat = lat + damping_force",
        ("tests/test_tire_lag.py",),
        "spring and damping force not clipped at mu_y F_z",
    ),
    # the second reference of the forces (tests/test_force_reference.py)
    Mutation(
        "lag-ellipse-on-motor-force",
        "rover_gym/physics/dynamics.py",
        "lat = lat * ellipse_factor(net, limit)",
        "lat = lat * ellipse_factor(motor, limit)",
        ("tests/test_force_reference.py",),
        "the friction ellipse of the lagged wheel on the motor force, not the net force",
    ),
    Mutation(
        "rolling-resistance-signed-wrong",
        "rover_gym/physics/drives.py",
        "clip(motor - rolling_force * tanh(x), -limit, limit)",
        "clip(motor + rolling_force * tanh(x), -limit, limit)",
        ("tests/test_force_reference.py",),
        "rolling resistance pushing the wheel along instead of opposing it",
    ),
    # two routes of the env over drawn configurations (tests/test_equalities.py)
    Mutation(
        "vector-python-reset-keeps-old-observation",
        "rover_gym/envs/core.py",
        "                obs[rows] = self.observe(np.flatnonzero(rows))\n",
        "",
        ("tests/test_equalities.py",),
        "a vector row reset in Python (noise, a randomised vehicle, a user path) shows its "
        "old episode's last observation",
    ),
    Mutation(
        "sb3-python-reset-loses-terminal-observation",
        "rover_gym/envs/core.py",
        "                terminal_obs[ended] = obs[ended]\n",
        "",
        ("tests/test_equalities.py",),
        "the SB3 adapter's terminal observation of a row reset in Python left unset",
    ),
    Mutation(
        "rollout-delay-queue-read-from-its-end",
        "rover_gym/envs/kernels/rollouts.py",
        "step_action[i, a] = pending[i, 0, a]",
        "step_action[i, a] = pending[i, delay - 1, a]",
        ("tests/test_equalities.py",),
        "a rollout applying the newest queued action instead of the oldest (delay >= 2)",
    ),
    # the committed results tied to the code (tests/test_results_current.py)
    Mutation(
        "metric-rms-as-mean-absolute",
        "agents/evaluation.py",
        '"rms_cross_track": float(np.sqrt(np.mean(cross**2))),',
        '"rms_cross_track": float(np.mean(np.abs(cross))),',
        ("tests/test_results_current.py",),
        "the benchmark's RMS cross-track error taken as the mean absolute error",
    ),
    # the cold start's interpreted kernels (tests/test_background_compile.py)
    Mutation(
        "twins-ignore-intrinsic-stand-ins",
        "rover_gym/_jit.py",
        "        if key in stand_ins:\n",
        "        if False:\n",
        ("tests/test_background_compile.py",),
        "the interpreter's twins call numba's intrinsic instead of its Python stand-in",
    ),
    Mutation(
        "background-switch-keeps-the-twins",
        "rover_gym/envs/_compiled.py",
        "            self.on_ready()\n",
        "            pass\n",
        ("tests/test_background_compile.py",),
        "the core's other calls stay on the twins after the background compile is done",
    ),
    # the slip lqr's capped speed floor on soil (tests/test_soil_control.py)
    Mutation(
        "soil-slip-floor-uncapped",
        "agents/controllers/lqr.py",
        "            hold_speed = SOIL_SLIP_HOLD_SPEED\n",
        "            hold_speed = math.inf\n",
        ("tests/test_soil_control.py::test_the_slip_lqr_on_soil_caps_its_speed_floor_from_rest",),
        "the slip lqr on soil holds its gains at 0.8 V_ref from rest, uncapped",
    ),
    Mutation(
        "soil-slip-integral-unheld",
        "agents/controllers/lqr.py",
        "            grow = 0.0  # the differential",
        "            grow = grow  # the differential",
        ("tests/test_soil_control.py",),
        "the slip lqr on soil growing its integral while the differential is saturated",
    ),
    Mutation(
        "soil-friction-use-in-the-firm-ellipse",
        "rover_gym/envs/kernels/rover.py",
        "        if soil_load > 0.0:  # the share",
        "        if soil_load > 1e300:  # the share",
        ("tests/test_soil_steady.py::test_a_slip_steady_state_on_soil_is_where_the_env_settles",),
        "the env's friction utilisation on soil taken in the firm tire's ellipse",
    ),
    Mutation(
        "height-field-edge-clamped",
        "rover_gym/terrain/heightfield.py",
        "        return 2.0 * heights[i, 0] - heights[i, 1]\n",
        "        return heights[i, 0]\n",
        ("tests/test_terrain.py",),
        "the height field's grid held flat past its edge instead of continued linearly",
    ),
    Mutation(
        "height-field-fall-rotation-sign",
        "rover_gym/terrain/ground.py",
        "cos_psi * fall_cos - sin_psi * fall_sin)",
        "cos_psi * fall_cos + sin_psi * fall_sin)",
        ("tests/test_height_field_env.py",),
        "the heading from the local ground's contour line rotated with a wrong sign",
    ),
    Mutation(
        "height-field-dynamics-ignore-the-ground-s-direction",
        "rover_gym/envs/kernels/rhs.py",
        "        lane[Lane.MASS, b], lane[Lane.INERTIA, b], lane[Lane.DOWN, b], sin_h, cos_h,",
        "        lane[Lane.MASS, b], lane[Lane.INERTIA, b], lane[Lane.DOWN, b], sin_psi, cos_psi,",
        ("tests/test_height_field_env.py",),
        "the weight's downhill pull taken along +y whatever way the local ground rises",
    ),
    Mutation(
        "patch-push-dropped",
        "rover_gym/envs/kernels/rhs.py",
        "    tilt = icfg[ICfg.HEIGHT_FIELD] != 0  # the wheels' patches push on a height field\n",
        "    tilt = False\n",
        ("tests/test_height_field_env.py",),
        "the wheels' own patches not pushing the rover where they tilt from its plane",
    ),
    Mutation(
        "patch-push-moment-sign",
        "rover_gym/terrain/ground.py",
        "    m_c = -cos2 * cos1 * xq + cos2 * yp\n",
        "    m_c = -cos2 * cos1 * xq - cos2 * yp\n",
        ("tests/test_height_field_env.py",),
        "the patches' yaw moment taking a wheel's lateral offset with the wrong sign",
    ),
    Mutation(
        "certificate-on-a-field-ignores-the-ground-s-direction",
        "rover_gym/analysis/feasibility.py",
        "        heading = math.atan2(sin_h, cos_h)",
        "        heading = math.atan2(math.sin(psi), math.cos(psi))",
        ("tests/test_height_field_env.py",),
        "the certificate on a height field taking the path's heading from the x axis",
    ),
    Mutation(
        "generated-terrain-first-map-only",
        "rover_gym/envs/kernels/rover.py",
        "    field = heights[int(rover[i, Rover.MAP])]\n",
        "    field = heights[0]\n",
        ("tests/test_generated_terrain_env.py",),
        "every rover on generated terrain driven over the pool's first map, not its episode's",
    ),
    Mutation(
        "generated-terrain-map-drawn-first",
        "rover_gym/envs/kernels/resets.py",
        "    slope_deg = draw[Draw.SLOPE_DEG]\n",
        "    slope_deg = draw[Draw.SLOPE_DEG] + 0.0 * "
        "(rng.integers(2) if draw[Draw.MAPS] > 1 else 0)\n",
        ("tests/test_generated_terrain_env.py",),
        "a draw before the episode's others, which moves every path and offset of a seed",
    ),
    Mutation(
        "slope-preview-across-the-heading",
        "rover_gym/envs/kernels/rover.py",
        "            field, x0, y0, cell, X + ahead * c, Y + ahead * s, psi,",
        "            field, x0, y0, cell, X + ahead * s, Y + ahead * c, psi,",
        ("tests/test_generated_terrain_env.py",),
        "the slope preview's ground taken beside the heading instead of ahead along it",
    ),
    Mutation(
        "residual-correction-unclipped",
        "agents/residual.py",
        "command + scale * np.clip(correction, -1.0, 1.0), -1.0, 1.0)",
        "command + scale * correction, -1.0, 1.0)",
        ("tests/test_residual.py",),
        "the residual wrapper scaling a correction outside the action space's bounds",
    ),
    Mutation(
        "crater-size-law-exponent",
        "rover_gym/terrain/generate.py",
        "    diameters = d_min * (1.0 - u * (1.0 - (d_min / d_max) ** b)) ** (-1.0 / b)",
        "    diameters = d_min * (1.0 - u * (1.0 - (d_min / d_max) ** b)) ** (-1.2 / b)",
        ("tests/test_terrain_generate.py",),
        "the inverse of the crater size distribution with a wrong exponent",
    ),
    Mutation(
        "stats-seeds-grid-tasks-without-the-path-group",
        "benchmarks/stats.py",
        '     ("algo", "policy"), ("env", "group")),',
        '     ("algo", "policy"), ("env",)),',
        ("tests/test_stats.py",),
        "benchmarks.stats's seeds-grid layout taking the id alone as the task",
    ),
)


def mutated_text(root: Path, mutation: Mutation) -> str:
    """The text of ``mutation.path`` under ``root`` with the mutation applied; ValueError
    if its ``old`` text does not occur exactly once there."""
    text = (root / mutation.path).read_text()
    count = text.count(mutation.old)
    if count != 1:
        raise ValueError(
            f"mutation {mutation.name!r}: its text occurs {count} times in {mutation.path}, "
            "not once; update benchmarks/mutations.py to the current source"
        )
    return text.replace(mutation.old, mutation.new)


def copy_checkout(root: Path, dest: Path) -> None:
    """Copy the files git tracks, and the untracked ones it does not ignore, to ``dest``."""
    listed = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=root, check=True, capture_output=True,
    ).stdout.decode()  # fmt: skip
    for name in filter(None, listed.split("\0")):
        source = root / name
        if not source.is_file():  # deleted in the work tree
            continue
        target = dest / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(source, target)


def run(mutation: Mutation, full: bool, jobs: int) -> tuple[str, str, float]:
    """``(outcome, detail, seconds)`` of the tests on a mutated copy: outcome ``caught``
    (a test failed: detail names the first), ``SURVIVED`` or ``error`` (pytest could not
    run them: detail is its last line)."""
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="rover-mutation-") as tmp:
        copy = Path(tmp)
        copy_checkout(ROOT, copy)
        (copy / mutation.path).write_text(mutated_text(ROOT, mutation))
        args = [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider"]
        if jobs > 1:
            args += ["-n", str(jobs)]
        args += [] if full else list(mutation.tests)
        # kernels compile in the test processes: a background compile's child outliving
        # the suite would still write into the copy while it is removed
        env = dict(os.environ, PYTHONPATH=str(copy), PYTHONDONTWRITEBYTECODE="1",
                   ROVER_GYM_BACKGROUND_COMPILE="0")  # fmt: skip
        proc = subprocess.run(args, cwd=copy, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    output = proc.stdout + proc.stderr
    if proc.returncode == 0:
        return "SURVIVED", "", seconds
    failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", output, flags=re.MULTILINE)
    if proc.returncode in (1, 2) and failed:  # 2: pytest-xdist's -x stops the session
        return "caught", failed[0], seconds
    last = output.strip().splitlines()[-1] if output.strip() else f"exit {proc.returncode}"
    return "error", last, seconds


def main(argv=None) -> int:
    parser = ArgumentParser(prog="python -m benchmarks.mutations", description=__doc__)
    parser.add_argument("--list", action="store_true", help="list the mutations and stop")
    parser.add_argument("--only", help="comma-separated mutation names (default: all)")
    parser.add_argument(
        "--full", action="store_true",
        help="run the whole suite of `make test` on each mutant, not only its named tests",
    )  # fmt: skip
    parser.add_argument("--jobs", type=int, default=2, help="pytest-xdist workers (default 2)")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error("--jobs must be at least 1")
    chosen = list(MUTATIONS)
    if args.only:
        names = [n.strip() for n in args.only.split(",") if n.strip()]
        known = {m.name: m for m in MUTATIONS}
        unknown = [n for n in names if n not in known]
        if unknown:
            parser.error(f"unknown mutation(s) {', '.join(unknown)}; --list names them")
        chosen = [known[n] for n in names]
    try:
        for mutation in chosen:
            mutated_text(ROOT, mutation)
    except ValueError as err:
        parser.error(str(err))
    if args.list:
        for m in chosen:
            print(f"{m.name:45s} {m.path}: {m.what}")
        return 0
    survived = 0
    for m in chosen:
        outcome, detail, seconds = run(m, args.full, args.jobs)
        survived += outcome != "caught"
        print(f"{outcome:9s} {m.name:45s} {seconds:6.0f} s  {detail}", flush=True)
    print(f"{len(chosen) - survived} of {len(chosen)} caught")
    return 1 if survived else 0


if __name__ == "__main__":
    sys.exit(main())
