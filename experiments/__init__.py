"""Scenario logic of the paper's experiments, where YAML is not enough.

`SCENARIOS` maps a config's `scenario:` key to the class that gives the
controller its references each tick (see `experiments.standing`).
"""

from experiments.standing import StandScenario
from experiments.walking import WalkScenario

SCENARIOS = {"stand": StandScenario, "walk": WalkScenario}
