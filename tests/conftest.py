"""Hypothesis profiles: ``ci`` (the default) draws the same examples on every run
(derandomised), so a failure in ``make test`` is reproducible from its log, which prints the
failing example and its reproduction blob; ``slow`` (``make test-slow`` sets
``HYPOTHESIS_PROFILE=slow``) draws ten times as many, from a fresh seed that a failure
prints."""

import os

from hypothesis import HealthCheck, settings

_COMMON = dict(deadline=None, print_blob=True, suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("ci", max_examples=50, derandomize=True, **_COMMON)
settings.register_profile("slow", max_examples=500, **_COMMON)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
