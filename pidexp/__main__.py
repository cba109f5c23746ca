"""``python -m pidexp``: the same command line as ``pidexp``."""

from pidexp.cli import app

app(prog_name="pidexp")
