"""Experiment configs (split into schema / loading / overrides in a later commit)."""

from pidexp.config.schema import *  # noqa: F401,F403
from pidexp.config.schema import _yaml_load  # noqa: F401
