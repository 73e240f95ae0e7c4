"""Train and evaluate Stable-Baselines3 agents on the rover envs: ``python train.py``, the
same command as the installed ``rover-train`` (:mod:`agents.training`; ``--help``)."""

from agents.training import main

if __name__ == "__main__":
    raise SystemExit(main())
