"""Hypothesis strategies generated from the config schema: valid configs and almost-valid
ones (one value just past its bound, of the wrong type, an unknown key, a missing one).

`config_data()` walks `ExperimentConfig`'s pydantic fields: bounds (gt / ge / lt / le,
max_length), literals, strictness, fixed-length tuples, nested sections. Values stay
in ranges a short run can afford (physics steps per tick, blocks, pushes), and a few
keys whose rules span several fields (the time steps, gain matrices) get their own
strategies; model validators the walk does not know make some "valid" drafts invalid,
which the tests accept as refusals like any other.
"""

from __future__ import annotations

import math
import types
import typing
from typing import Any, Literal

import annotated_types as at
from hypothesis import strategies as st
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from pidexp.config import ExperimentConfig

# keys left out: they need OpenGL (render), are a study (sweep) or are refusals of their own
SKIP = {("render",), ("sweep",), ("ci",), ("variant",), ("name",), ("figure",)}
NUMBER_CAP = 1e4  # |value| of an unbounded number, so that valid configs mostly run
COUNT_CAP = 4  # items of a list, blocks, random pushes: a short run's worth


def _bounds(metadata: list) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for m in metadata:
        if isinstance(m, FieldInfo):
            out.update(_bounds(m.metadata))
        for name in ("gt", "ge", "lt", "le", "max_length", "min_length"):
            if hasattr(m, name) and isinstance(m, (at.Gt, at.Ge, at.Lt, at.Le, at.MaxLen,
                                                   at.MinLen)):
                out[name] = getattr(m, name)
    return out


def _unwrap(tp: Any, metadata: list) -> tuple[Any, list]:
    while typing.get_origin(tp) is typing.Annotated:
        args = typing.get_args(tp)
        tp, metadata = args[0], metadata + list(args[1:])
    return tp, metadata


def _number(kind: type, b: dict[str, Any]) -> st.SearchStrategy:
    lo = b.get("ge", b.get("gt", -NUMBER_CAP))
    hi = b.get("le", b.get("lt", NUMBER_CAP))
    lo, hi = max(lo, -NUMBER_CAP), min(hi, NUMBER_CAP)
    if kind is int:
        lo = math.floor(lo) + (1 if "gt" in b and lo == b["gt"] else 0)
        hi = math.ceil(hi) - (1 if "lt" in b and hi == b["lt"] else 0)
        return st.integers(int(lo), int(min(hi, lo + 50)))
    return st.floats(lo, hi, exclude_min="gt" in b, exclude_max="lt" in b,
                     allow_nan=False, allow_infinity=False)


def value(tp: Any, metadata: list | None = None, path: tuple = ()) -> st.SearchStrategy:
    """Valid JSON-like values of a schema type (a field's annotation and metadata)."""
    special = SPECIAL.get(path)
    if special is not None:
        return special
    tp, metadata = _unwrap(tp, list(metadata or []))
    b = _bounds(metadata)
    origin = typing.get_origin(tp)
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return section(tp, path)
    if origin in (typing.Union, types.UnionType):
        return st.one_of([value(a, [], path) for a in typing.get_args(tp)])
    if origin is Literal:
        return st.sampled_from(typing.get_args(tp))
    if tp is type(None):
        return st.none()
    if tp is bool:
        return st.booleans()
    if tp in (int, float):
        return _number(tp, b)
    if tp is str:
        return st.text("abcxyz_", min_size=b.get("min_length", 0), max_size=6)
    if origin in (tuple, list):
        args = typing.get_args(tp)
        if origin is tuple and args and args[-1] is not Ellipsis:
            return st.tuples(*(value(a, [], path + (i,)) for i, a in enumerate(args))).map(list)
        n = min(b.get("max_length", COUNT_CAP), COUNT_CAP)
        return st.lists(value(args[0], [], path + ("*",)), min_size=b.get("min_length", 0),
                        max_size=n)
    if origin is dict:
        return st.dictionaries(st.text("abc", min_size=1, max_size=3), st.integers(0, 3),
                               max_size=2)
    return st.one_of(st.none(), st.integers(-3, 3), st.text(max_size=3))


def section(model: type[BaseModel], path: tuple = ()) -> st.SearchStrategy[dict]:
    """Mappings of a config section: each key given (a valid value) or left to its default."""
    required, optional = {}, {}
    for name, field in model.model_fields.items():
        key = path + (name,)
        if key in SKIP:
            continue
        strategy = value(field.annotation, field.metadata, key)
        (required if field.is_required() else optional)[name] = strategy
    return st.fixed_dictionaries(required, optional=optional)


@st.composite
def _time_steps(draw) -> dict:
    sim_dt = draw(st.sampled_from([0.00025, 0.0005, 0.001]))
    return {"sim": {"dt": sim_dt, "friction": draw(st.floats(0.05, 2.0)),
                    "noslip_iterations": draw(st.integers(0, 30))},
            "control": {"dt": sim_dt * draw(st.integers(1, 10))}}


def _gain(d: int) -> st.SearchStrategy:
    return st.lists(st.floats(0.0, 5000.0), min_size=d, max_size=d)


def _ordered(lo: float, hi: float, n: int = 2, strict: bool = False) -> st.SearchStrategy:
    """n sorted numbers in [lo, hi] (strictly increasing pairs when `strict`)."""
    numbers = st.lists(st.floats(lo, hi), min_size=n, max_size=n).map(sorted)
    return numbers.filter(lambda v: not strict or v[0] < v[-1])


def _region() -> st.SearchStrategy:
    return st.tuples(_ordered(-3.0, 3.0, strict=True), _ordered(-3.0, 3.0, strict=True)).map(
        lambda xy: [*xy[0], *xy[1]])


SPECIAL: dict[tuple, st.SearchStrategy] = {
    ("scenario",): st.sampled_from(["stand", "walk"]),
    ("duration",): st.floats(0.0025, 0.05),
    ("sim",): st.just({}),  # drawn with control by _time_steps
    ("control",): st.just({}),
    ("controller", "solver"): st.just("piqp"),
    ("controller", "torso", "stiffness"): _gain(6),
    ("controller", "torso", "damping"): _gain(6),
    ("controller", "swing", "stiffness"): _gain(3),
    ("controller", "swing", "damping"): _gain(3),
    ("terrain", "blocks", "count"): st.integers(0, COUNT_CAP),
    ("random_pushes", "count"): st.integers(0, COUNT_CAP),
    ("random_pushes", "window"): _ordered(0.0, 0.05, strict=True),
    ("random_pushes", "duration"): _ordered(0.001, 0.05),
    ("random_pushes", "force"): _ordered(0.0, 500.0),
    ("random_pushes", "targets"): st.lists(st.fixed_dictionaries(
        {"body": st.sampled_from(["base", "LF_SHANK"])}), min_size=1, max_size=2),
    ("controller", "gravity_comp", "t_start"): st.just(0.0),
    ("controller", "gravity_comp", "t_end"): st.floats(0.0, 0.05),
    ("walk", "sequence"): st.permutations(["LF", "RF", "LH", "RH"]),
    ("terrain", "blocks", "height"): _ordered(0.0, 0.1),
    ("terrain", "blocks", "size"): _ordered(0.01, 0.5),
    ("terrain", "blocks", "region"): _region(),
    ("disturbances", "*", "body"): st.sampled_from(["base", "LF_SHANK", "RH_THIGH"]),
    ("disturbances", "*", "start"): st.floats(0.0, 0.002),  # < the shortest duration
    ("disturbances", "*", "duration"): st.floats(0.001, 0.1),
    ("disturbances", "*", "force"): st.lists(st.floats(-2000, 2000), min_size=3, max_size=3),
    ("random_pushes", "targets", "*", "body"): st.sampled_from(["base", "LF_SHANK"]),
    ("expect",): st.lists(st.fixed_dictionaries({
        "metric": st.sampled_from(["fall", "slip_max", "cone_max_measured", "completed"]),
        "op": st.sampled_from(["<", "<=", ">", ">=", "=="]),
        "value": st.floats(-1.0, 2.0)}), max_size=2),
    ("variants",): st.dictionaries(
        st.sampled_from(["a", "b", "c"]),
        st.fixed_dictionaries({}, optional={
            "controller": st.fixed_dictionaries({}, optional={
                "mu": st.floats(0.05, 1.5), "use_fext_hat": st.booleans()}),
            "stance": st.fixed_dictionaries({}, optional={
                "swing_leg": st.sampled_from(["LF", "RH", None])})}),
        max_size=2),
}


@st.composite
def valid_config(draw) -> dict:
    data = draw(section(ExperimentConfig))
    data.update(draw(_time_steps()))
    if data.get("variants"):  # expectations name a variant when there are variants
        for e in data.get("expect", []):
            e["variant"] = draw(st.sampled_from(sorted(data["variants"])))
    return data


def _leaves(node: Any, path: tuple = ()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield path + (k,), v
            yield from _leaves(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield path + (i,), v
            yield from _leaves(v, path + (i,))


def _past_bound(v: Any) -> st.SearchStrategy:
    if isinstance(v, bool):
        return st.sampled_from([0, 1, "yes", None])
    if isinstance(v, (int, float)):
        return st.sampled_from([-1, -1e-12, 0, 0.0, 1e300, -1e300, float("nan"), float("inf"),
                                10**19, 2**64, "1", True, [v]])
    if isinstance(v, str):
        return st.sampled_from(["", "zz", "a\n", "x" * 300, 1, None])
    if isinstance(v, list):
        return st.sampled_from([[], [1.0] * 7, [[1, 2], [3]], "list", [None] * len(v)])
    return st.sampled_from([[], 0, "mapping", None])


@st.composite
def almost_valid_config(draw) -> dict:
    """A valid draft with one thing wrong: a value past its bound or of the wrong type, an
    unknown key, a key dropped."""
    data = draw(valid_config())
    leaves = list(_leaves(data))
    if not leaves:
        return {**data, "unknwn": 1}
    path, old = draw(st.sampled_from(leaves))
    parent = data
    for part in path[:-1]:
        parent = parent[part]
    action = draw(st.sampled_from(["bound", "bound", "drop", "unknown"]))
    if action == "drop" and isinstance(parent, dict):
        del parent[path[-1]]
    elif action == "unknown" and isinstance(parent, dict):
        parent[draw(st.sampled_from(["mu_", "dtt", "Sim", "seed2"]))] = 1
    else:
        parent[path[-1]] = draw(_past_bound(old))
    return data


def config_data() -> st.SearchStrategy[dict]:
    return st.one_of(valid_config(), almost_valid_config())
