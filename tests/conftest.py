"""Shared pytest fixtures and settings for the ltlswarm suite."""

from __future__ import annotations

import os

# Never reach a model hub: the embedding model ships inside a PyPI package.
os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("TRANSFORMERS_OFFLINE", "1")
