"""``python -m pidexp``: the same command line as ``pidexp``."""

from pidexp.cli import main

main(prog_name="pidexp")
