"""What made a run: its identity, recorded in metrics.json, and the check that a variant
folder's results belong to the experiment whose folder holds them.

A run's identity is the SHA-256 of the resolved config it ran (the exact text of its
``config.yaml``), the digest of the code that ran it (``code_sha256``, `code_digest`), the
package version and, when pidexp runs from a git checkout, the commit (and whether its
code, `CODE_PATHS`, had uncommitted changes). A variant folder's results are a result of
the experiment when

1. its ``config.yaml``, read with today's schema, equals the experiment's resolution of
   that variant in every key the run depends on (keys added to the schema since, with
   their defaults, change nothing; `NOT_RUN` keys, which only name, describe or judge
   the experiment, the variant's name and the controller keys that mean nothing for its
   `controller.kind` are not compared), and
2. its metrics.json's ``identity.config_sha256`` is that file's hash (the metrics were
   written by the run of that config, not left by an earlier one).

A folder that fails either is *stale*: `pidexp check`, `plot`, `report` and a sweep's
resume do not take it for a result, and a rerun removes its metrics.json before the first
run starts. metrics.json without an identity (written before pidexp recorded one) is
checked by (1) only.

"The same code" is the same `code_digest`: the bytes of every file of `CODE_PATHS`
(the sources of pidexp and experiments, and pyproject.toml with its dependency pins),
whatever the commit says (a docs commit changes no run; an uncommitted edit of a source
does). A sweep resumes (skips) a run only when it is a result of the same config by (1)
and (2) *and* its identity records this code's digest (`other_code`); a run of other
code, or one without a digest (older), runs again (`pidexp.orchestration.resume`).
`pidexp check`, `plot` and `report` judge a result of the same config whatever code made
it (committed results were made by earlier commits): they show its code (`code_label`)
and `check` notes variants made by different code.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import subprocess
from pathlib import Path
from typing import Any, Optional

from pidexp.config import ExperimentConfig, load_config
from pidexp.config.kinds import run_keys
from pidexp.errors import ConfigError

IDENTITY_KEY = "identity"
NOT_RUN = ("name", "description", "figure", "expect", "ci", "sweep")
"""Keys of a resolved config that no run depends on: its results are those of the config
without them (``--variant b`` judges fewer expectations; a renamed experiment runs alike)."""
_PACKAGE_DIR = Path(__file__).resolve().parents[1]  # .../pidexp
CODE_PATHS = ("pidexp", "experiments", "pyproject.toml")
"""What a run's results depend on besides its config (which its config.yaml records in
full): `git_dirty` says whether these had uncommitted changes, so that editing a config
or a result beside the code does not mark the code as changed; `code_digest` hashes
their files."""
CODE_KEY = "code_sha256"


def config_sha256(config_text: str) -> str:
    return hashlib.sha256(config_text.encode("utf-8")).hexdigest()


def code_digest(root: Path = _PACKAGE_DIR.parent) -> str:
    """SHA-256 of the relative path and bytes of every file of `CODE_PATHS` under `root`
    (those it has), in sorted order, without ``__pycache__`` folders and dot files."""
    digest = hashlib.sha256()
    for top in CODE_PATHS:
        start = root / top
        files = sorted(start.rglob("*")) if start.is_dir() else [start]
        for path in files:
            parts = path.relative_to(root).parts
            if (not path.is_file() or "__pycache__" in parts
                    or any(part.startswith(".") for part in parts)):
                continue
            digest.update(path.relative_to(root).as_posix().encode() + b"\0")
            digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


@functools.lru_cache(maxsize=1)
def code_identity() -> dict[str, Any]:
    """``{code_sha256, pidexp_version, git_commit, git_dirty}`` of the running code (once
    per process; the git keys are None unless pidexp runs from its own git checkout)."""
    try:
        version: Optional[str] = importlib.metadata.version("pidexp")
    except importlib.metadata.PackageNotFoundError:
        version = None
    commit, dirty = None, None
    top = _git("rev-parse", "--show-toplevel")
    if top is not None and (Path(top) / "pidexp").resolve() == _PACKAGE_DIR:
        commit = _git("rev-parse", "HEAD")
        status = _git("status", "--porcelain", "--untracked-files=no", "--",
                      *(f":(top){path}" for path in CODE_PATHS))
        dirty = None if status is None else bool(status)
    return {CODE_KEY: code_digest(), "pidexp_version": version, "git_commit": commit,
            "git_dirty": dirty}


def _git(*args: str) -> Optional[str]:
    try:
        done = subprocess.run(["git", *args], cwd=_PACKAGE_DIR, capture_output=True,
                              text=True, timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def run_identity(config_text: str) -> dict[str, Any]:
    """The identity recorded in metrics.json of the run of `config_text` (its config.yaml)."""
    return {"config_sha256": config_sha256(config_text), **code_identity()}


def code_label(identity: Any) -> str:
    """``pidexp 0.1.0 at 1a2b3c4d (with uncommitted changes), code 0f1e2d3c`` or
    ``unknown code (no identity)``."""
    if not isinstance(identity, dict):
        return "unknown code (no identity)"
    text = f"pidexp {identity.get('pidexp_version') or '?'}"
    if identity.get("git_commit"):
        text += f" at {str(identity['git_commit'])[:10]}"
        if identity.get("git_dirty"):
            text += " (with uncommitted changes)"
    if isinstance(identity.get(CODE_KEY), str):
        text += f", code {identity[CODE_KEY][:8]}"
    return text


def other_code(metrics: dict) -> Optional[str]:
    """None when metrics.json's identity records the running code's digest, else the code
    that made it (`code_label`; without a digest: older than digests, not comparable)."""
    identity = metrics.get(IDENTITY_KEY)
    if isinstance(identity, dict) and identity.get(CODE_KEY) == code_identity()[CODE_KEY]:
        return None
    if not isinstance(identity, dict) or isinstance(identity.get(CODE_KEY), str):
        return code_label(identity)
    return f"{code_label(identity)}, no code digest"


def stale_reason(
    run_dir: Path, expected: Optional[ExperimentConfig], metrics: dict
) -> Optional[str]:
    """Why run_dir's results are not a run of `expected` (a resolved variant config; None:
    check only that metrics.json is from the run of its config.yaml), or None when they
    are (see the module docstring)."""
    path = run_dir / "config.yaml"
    try:
        text = path.read_text(encoding="utf-8")
        stored = load_config(path)
    except (OSError, UnicodeDecodeError, ConfigError) as exc:
        return f"its config.yaml cannot be read ({' '.join(str(exc).split())[:120]})"
    difference = None
    if expected is not None:
        difference = first_difference(_run_keys(stored), _run_keys(expected))
    if difference is not None:
        key, ran, wanted = difference
        show = lambda v: " ".join(repr(v).split())[:40]  # noqa: E731
        return f"made by another config ({key}: {show(ran)} there, {show(wanted)} now)"
    identity = metrics.get(IDENTITY_KEY)
    if identity is None:
        return None
    recorded = identity.get("config_sha256") if isinstance(identity, dict) else None
    if recorded != config_sha256(text):
        return "its metrics.json was not written by the run of its config.yaml"
    return None


def _run_keys(cfg: ExperimentConfig) -> dict[str, Any]:
    """The keys a run depends on (`pidexp.config.kinds.run_keys`: neither the variant's
    name nor controller keys that mean nothing for its kind, so that a variant that
    shares another's run matches that run's folder)."""
    return run_keys(cfg, NOT_RUN)


def first_difference(a: Any, b: Any, path: str = "") -> Optional[tuple[str, Any, Any]]:
    """``(dotted key, a's value, b's value)`` where two JSON values first differ, or None."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in list(a) + [k for k in b if k not in a]:
            found = first_difference(a.get(key), b.get(key), f"{path}.{key}" if path else key)
            if found is not None:
                return found
        return None
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            found = first_difference(x, y, f"{path}.{i}" if path else str(i))
            if found is not None:
                return found
        return None
    return None if a == b else (path or "<top level>", a, b)
