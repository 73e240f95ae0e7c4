"""rover_gym main job.

Training PPO on SlipSteerRover-v0 arrives with the Stable-Baselines3 issue. Until then
``python train.py`` (``make train``) runs the steady-state demo of the physics core: the
paper's two rovers on a 5 m radius, conventional and slip steering, over a speed sweep.
"""

from __future__ import annotations

import sys

from rover_gym import steady_state


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv:
        print(
            "train.py takes no arguments yet (training arrives with the SB3 issue)", file=sys.stderr
        )
        return 2
    for vehicle in ("mer", "lrv"):
        for mode in ("dynamic", "slip"):
            print(f"\n== {vehicle}, {mode} steering, radius 5 m ==", flush=True)
            steady_state.main(
                ["--vehicle", vehicle, "--mode", mode, "--radius", "5", "--sweep-speed", "0.1:2:8"]
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
