"""``python -m marine_pbc``: the same as the ``marine-pbc`` command."""

from marine_pbc.cli import main

raise SystemExit(main())
