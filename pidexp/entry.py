"""The ``pidexp`` program (``[project.scripts]``, ``python -m pidexp``).

A stop (SIGINT, SIGTERM) while the program starts (Python importing the command line and
typer, typer parsing the arguments: ~0.2 s, longer on a loaded machine) ends it with one
line and exit 128 + signal, as a stop at any later moment does (`pidexp.cli_errors`): the
handler is installed here, before those imports, and replaced by the command's own when
it begins. Only a stop while the interpreter itself starts (before this module runs) is
Python's own. ``python -m pidexp.cli`` installs the same handler in its first lines.
"""

from __future__ import annotations

# (the standard library and pidexp.errors only: ~3 ms)
from pidexp.orchestration.interrupt import catch_start


def main() -> None:
    """The command line, with a stop during its imports and parsing reported in one line."""
    catch_start()
    from pidexp.cli import main as command_line  # typer and the commands (the slow part)

    command_line(prog_name="pidexp")
