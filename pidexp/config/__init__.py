"""Typed, frozen experiment configs: the schema, YAML loading, ``--set`` overrides, variants.

- `pidexp.config.schema`: `ExperimentConfig`, composed from each subsystem's section
  (`pidexp.sim.config`, `pidexp.control.config`, `pidexp.gait.config`), all built on
  `pidexp.fields`;
- `pidexp.config.parsing`: YAML text and one-line validation errors;
- `pidexp.config.overrides`: ``--set dotted.key=value``;
- `pidexp.config.loading`: `load_config`, `load_config_dict`, `dump_config`, variants;
- `pidexp.config.variants`: one variant, a subset, another duration, the CI horizon;
- `pidexp.config.kinds`: controller keys per `controller.kind`, variants that share a run.

This package re-exports the public names of all of them.
"""

from pidexp.config.kinds import check_kind_keys, run_identity, shared_runs
from pidexp.config.loading import dump_config, load_config, load_config_dict, variant_configs
from pidexp.config.overrides import apply_overrides, check_variant_names
from pidexp.config.parsing import parse_yaml
from pidexp.config.schema import (
    AxisLabel,
    CameraConfig,
    CaseGrid,
    CIConfig,
    Expectation,
    ExperimentConfig,
    PolarGrid,
    RangeGrid,
    RenderConfig,
    SliceConfig,
    SweepConfig,
    SweepPlotConfig,
    axis_values,
    polar_vector,
    slice_axis_names,
)
from pidexp.config.variants import quick, restrict_variants, select_variant, with_duration
from pidexp.control.config import (
    ControllerConfig,
    EstimatorConfig,
    GravityCompConfig,
    ImpedanceConfig,
    ModelErrorConfig,
    SwingImpedance,
    TorsoImpedance,
)
from pidexp.gait.config import StanceConfig, WalkConfig
from pidexp.sim.config import (
    BlocksConfig,
    ControlConfig,
    Disturbance,
    PushTarget,
    RandomPushesConfig,
    SimConfig,
    TerrainConfig,
)

__all__ = [
    "AxisLabel", "CaseGrid", "RangeGrid", "SliceConfig", "axis_values", "polar_vector",
    "slice_axis_names",
    "BlocksConfig", "CIConfig", "CameraConfig", "ControlConfig", "ControllerConfig",
    "Disturbance", "EstimatorConfig", "Expectation", "ExperimentConfig", "GravityCompConfig",
    "ImpedanceConfig", "ModelErrorConfig", "PolarGrid", "PushTarget", "RandomPushesConfig",
    "RenderConfig", "SimConfig", "StanceConfig", "SweepConfig", "SweepPlotConfig",
    "SwingImpedance", "TerrainConfig", "TorsoImpedance", "WalkConfig", "apply_overrides",
    "check_kind_keys", "check_variant_names", "dump_config", "load_config", "load_config_dict", "parse_yaml", "quick",
    "restrict_variants", "run_identity", "select_variant", "shared_runs", "variant_configs",
    "with_duration",
]
