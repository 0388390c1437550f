"""``python -m marine_pbc``: the same as the ``marine-pbc`` command."""

import sys

try:
    from marine_pbc.cli import main
except KeyboardInterrupt:  # Ctrl-C before main() could install its handlers
    sys.stderr.write("marine-pbc: interrupted\n")
    raise SystemExit(130) from None

raise SystemExit(main())
