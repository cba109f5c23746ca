"""Controller kinds in configs: keys that mean nothing for a kind, and runs they share.

Each `controller.kind` reads only some keys of `controller:`
(`pidexp.control.config.meaningful_keys`). Two rules follow (docs/BASELINES.md):

- A key that means nothing for the kind is refused, in one line, where the kind is
  chosen explicitly: in a YAML file (its base or a variant) that names the kind, or among
  the ``--set`` options when the kind is named there or in the file. A figure config run
  with ``--set controller.kind=wbqp`` keeps its keys for the paper's controller: they
  have no effect on the baseline.
- Variants that differ only in such keys are one run (`shared_runs`): a figure's
  variants that differ in ``constrained_space`` run once under ``wbqp``.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

from pidexp.config.parsing import _show, parse_yaml
from pidexp.config.schema import ExperimentConfig
from pidexp.control.config import KINDS, meaningful_keys
from pidexp.errors import ConfigError


def _refuse(source: str, where: str, value: Any, kind: str) -> None:
    key = where.rsplit(".", 1)[-1]
    owners = [k for k in KINDS if key in meaningful_keys(k)]
    raise ConfigError(
        f"{source}: {where}: {_show(value)}: means nothing for controller.kind {kind} "
        f"(it configures {', '.join(owners)}): remove it"
    )


def _check_section(section: Any, kind: Any, source: str, prefix: str) -> None:
    if kind not in KINDS or not isinstance(section, dict):
        return
    for key, value in section.items():
        if key not in meaningful_keys(kind):
            _refuse(source, f"{prefix}controller.{key}", value, kind)


def check_kind_keys(data: Any, overrides: Sequence[str], source: str) -> None:
    """Raise ConfigError for a controller key that means nothing for a kind chosen
    explicitly (module docstring). `data`: the file's mapping, before `overrides`."""
    if not isinstance(data, dict):
        return
    controller = data.get("controller")
    file_kind = controller.get("kind") if isinstance(controller, dict) else None
    _check_section(controller, file_kind, source, "")
    variants = data.get("variants") if isinstance(data.get("variants"), dict) else {}
    own_kind = {}  # a variant's own kind in the file
    for name, changes in variants.items():
        section = changes.get("controller") if isinstance(changes, dict) else None
        own_kind[name] = section.get("kind") if isinstance(section, dict) else None
        _check_section(section, own_kind[name] or file_kind, source, f"variants.{name}.")
    parsed = []
    for item in overrides:
        key, sep, text = item.partition("=")
        if sep:
            parsed.append((key.strip().split("."), text))
    set_kind = {tuple(p[:-2]): parse_yaml(t, f"--set {'.'.join(p)}") for p, t in parsed
                if p[-2:] == ["controller", "kind"] and len(p) in (2, 4)}
    base_kind = set_kind.get((), file_kind)
    for parts, text in parsed:
        if len(parts) == 2 and parts[0] == "controller":
            kind = base_kind
        elif len(parts) == 4 and parts[0] == "variants" and parts[2] == "controller":
            kind = (set_kind.get(("variants", parts[1])) or own_kind.get(parts[1])
                    or base_kind)
        else:
            continue
        if parts[-1] != "kind" and kind in KINDS and parts[-1] not in meaningful_keys(kind):
            _refuse(source, f"--set {'.'.join(parts)}", parse_yaml(text, "--set"), kind)


def run_keys(cfg: ExperimentConfig, ignore: Sequence[str] = ()) -> dict[str, Any]:
    """The resolved config's keys a run of it depends on: all but its variant name, the
    controller keys that mean nothing for its kind, ``log.writer`` (which process writes
    the files, not what they hold) and the top-level keys `ignore`."""
    data = cfg.model_dump(mode="json")
    for key in ("variant", *ignore):
        data.pop(key, None)
    data["log"].pop("writer", None)
    keep = meaningful_keys(cfg.controller.kind)
    data["controller"] = {k: v for k, v in data["controller"].items() if k in keep}
    return data


def run_identity(cfg: ExperimentConfig) -> str:
    """`run_keys` as text: two configs with the same are one run."""
    return json.dumps(run_keys(cfg), sort_keys=True)


def shared_runs(configs: dict[str, ExperimentConfig]) -> dict[str, str]:
    """Variant -> the variant whose run it is: the first one with the same `run_identity`
    (itself when there is none before it)."""
    first: dict[str, str] = {}
    out = {}
    for name, cfg in configs.items():
        out[name] = first.setdefault(run_identity(cfg), name)
    return out
