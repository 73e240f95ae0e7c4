"""The turns on the spot, from rest, by each controller of the point_turn task."""

from __future__ import annotations

import math

import numpy as np

from .cases import ENV_IDS

# the compiled physics, the agents and matplotlib are imported in the functions that use
# them: rover-bench --help and a report from a saved CSV (--summary-from) need none of it

POINT_TURNS = ((30.0, 0.0), (90.0, 0.0), (180.0, 0.0), (90.0, 10.0))


def run_point_turns(vehicles=("mer", "lrv"), turns=POINT_TURNS, progress=print) -> list[dict]:
    """The turn on the spot (``point_turn`` task) of each preset by each controller that
    drives it (:func:`agents.controllers_for` with ``point_turn=True``), from rest by each
    heading change of ``turns`` ((degrees, slope degrees) pairs). One row per case: whether
    it finished (``completed``: heading within the env's tolerance at standstill), the
    time to turn (s), the drive and sliding energy (J), the peak friction use of any wheel,
    the drift of G (m), the final heading error (rad) and the breakaway force the closed
    form gives (:func:`rover_gym.analysis.steady_state.point_turn_breakaway`, N per wheel)."""
    import gymnasium as gym

    import rover_gym  # noqa: F401
    from agents import controllers_for, make_controller
    from rover_gym.analysis.steady_state import point_turn_breakaway

    rows = []
    for vehicle in vehicles:
        for angle_deg, slope_deg in turns:
            env = gym.make(
                ENV_IDS["slip"], task="point_turn", vehicle=vehicle,
                turn_angle=math.radians(angle_deg), slope_deg=slope_deg, max_episode_steps=1000,
            )  # fmt: skip
            base = env.unwrapped
            for name in controllers_for("slip", privileged=False, point_turn=True):
                policy = make_controller(name, env)
                policy.reset()
                obs, info = env.reset(seed=0)
                peak, drift, steps, done = 0.0, 0.0, 0, False
                while not done:
                    obs, _, term, trunc, info = env.step(policy.predict(obs)[0])
                    peak = max(peak, float(np.max(info["friction_utilisation"])))
                    drift = max(drift, float(info["cross_track"]))
                    steps += 1
                    done = term or trunc
                rows.append(
                    {
                        "vehicle": vehicle,
                        "turn_deg": angle_deg,
                        "slope_deg": slope_deg,
                        "controller": name,
                        "completed": float(bool(info["success"])),
                        "time": steps * base.cfg.control_dt,
                        "drive_energy": float(info["drive_energy"]),
                        "sliding_energy": float(info["sliding_energy"]),
                        "peak_friction": peak,
                        "drift": drift,
                        "final_heading_error": float(info["heading_error"]),
                        "breakaway_force": point_turn_breakaway(base.vehicle, base.cfg.interaction),
                    }
                )
            progress(f"point turn {vehicle} {angle_deg:g} deg on {slope_deg:g} deg")
    return rows


def point_turn_table(rows: list[dict]) -> str:
    """The Markdown table of :func:`run_point_turns`' rows (or those read from its CSV)."""
    from agents.evaluation import markdown_table

    rows = [
        {k: (float(v) if k not in ("vehicle", "controller") else v) for k, v in r.items()}
        for r in rows
    ]
    for r in rows:
        r["completed"] = "yes" if r["completed"] else "no"
    return markdown_table(
        rows,
        ["vehicle", "turn_deg", "slope_deg", "controller", "completed", "time",
         "drive_energy", "sliding_energy", "peak_friction", "drift", "final_heading_error",
         "breakaway_force"],
        ["vehicle", "turn (deg)", "slope (deg)", "controller", "finished", "time (s)",
         "drive (J)", "sliding (J)", "peak friction", "drift of G (m)", "final e_psi (rad)",
         "breakaway dF_x, flat (N)"],
    )  # fmt: skip
