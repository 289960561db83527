"""Shared pytest configuration.

Hypothesis runs under a fixed, derandomized profile ``ci`` unless ``HYPOTHESIS_PROFILE`` names
another (``dev`` explores more examples with fresh randomness), so a test run is reproducible.
"""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, deadline=None, max_examples=40, print_blob=True)
settings.register_profile("dev", deadline=None, max_examples=200)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
