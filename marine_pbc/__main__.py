"""``python -m marine_pbc``: the same as the ``marine-pbc`` command."""

import sys

try:
    from marine_pbc.cli.main import main

    status = main()
except KeyboardInterrupt:  # Ctrl-C before main() installed its handlers, or after it
    sys.stderr.write("marine-pbc: interrupted\n")
    status = 130

raise SystemExit(status)
