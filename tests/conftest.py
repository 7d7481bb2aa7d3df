"""Test-wide settings: Hypothesis runs the same examples on every machine.

``make test`` (and CI) use the ``deterministic`` profile, so a landing never
depends on which random examples a run happened to draw, nor on how fast the
machine is. To hunt for new failures, draw random examples (500 where a test
does not set its own count)::

    HYPOTHESIS_PROFILE=explore .venv/bin/python -m pytest -q -n 2
"""

from __future__ import annotations

import os

from hypothesis import settings

# no per-example deadline either: a slow or busy CI machine must not fail a correct test
settings.register_profile("deterministic", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("explore", derandomize=False, deadline=None, print_blob=True, max_examples=500)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))
