"""Shared pytest configuration: keep test runs hermetic and headless."""

from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")

# Compiled solver problems are cached per machine; tests share one cache directory so a
# CI run compiles each formulation once.
os.environ.setdefault("AEROGRASP_CACHE_DIR", os.path.join(os.path.expanduser("~"), ".cache", "aerograsp"))
