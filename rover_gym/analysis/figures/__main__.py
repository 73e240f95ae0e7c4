"""``python -m rover_gym.analysis.figures``."""

from .plots import main

raise SystemExit(main())
