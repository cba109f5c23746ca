"""numba's cache is kept per version of the compiled modules (pidexp.compiled)."""

import os
import subprocess
import sys
from pathlib import Path

from pidexp import compiled


def test_digest_follows_the_compiled_modules_only(tmp_path):
    (tmp_path / "sub").mkdir()
    kernel = tmp_path / "sub" / "kernel.py"
    plain = tmp_path / "plain.py"
    kernel.write_text("from numba import njit\n\n\ndef f():\n    return 1\n")
    plain.write_text("# mentions numba in a comment only\nimport math\n")
    assert compiled.compiled_sources(tmp_path) == [kernel]
    before = compiled.source_digest(tmp_path)
    plain.write_text("import math\nX = 2\n")
    assert compiled.source_digest(tmp_path) == before
    kernel.write_text("from numba import njit\n\n\ndef f():\n    return 2\n")
    assert compiled.source_digest(tmp_path) != before


def test_every_compiled_module_takes_its_options_from_pidexp_compiled():
    sources = compiled.compiled_sources()
    names = {p.relative_to(compiled.PACKAGE).as_posix() for p in sources}
    assert {"control/fast/tick.py", "control/fast/linalg.py", "sim/contacts.py"} <= names
    for path in sources:  # a literal cache=True would cache beside the source again
        assert "cache=True" not in path.read_text(encoding="utf-8"), path


def test_the_cache_lands_in_the_folder_of_this_source(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    code = ("import numpy as np\n"
            "from pidexp.sim.contacts import foot_sums\n"
            "import numba\n"
            "contact, force, axes = foot_sums(np.ones((1, 3)), np.eye(3)[None], "
            "np.array([2]), np.array([False]))\n"
            "assert contact.tolist() == [False, False, True, False]\n"
            "print(numba.config.CACHE_DIR)\n")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True).stdout.strip()
    folder = tmp_path / f"numba-{compiled.source_digest()}"
    assert Path(out) == folder
    index = [p.name for p in folder.rglob("*.nbi")]
    assert any(name.startswith("contacts.foot_sums") for name in index), index
