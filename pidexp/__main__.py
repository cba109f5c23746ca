"""``python -m pidexp``: the same program as ``pidexp`` (`pidexp.entry`)."""

from pidexp.entry import main

main()
