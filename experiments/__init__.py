"""The paper's scenarios, where YAML is not enough: each registers into
`pidexp.scenarios.SCENARIOS` with ``@register_scenario(name)``.

`pidexp.scenarios.get_scenario` imports this package on first use; the modules
below are the built-in scenarios (a new one is a module here, imported below).
"""

from experiments import standing, walking  # noqa: F401 (each module registers its scenario)
