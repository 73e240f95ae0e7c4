"""``python -m benchmarks.steering``."""

from .cli import main

raise SystemExit(main())
