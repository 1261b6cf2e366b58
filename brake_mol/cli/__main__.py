"""``python -m brake_mol.cli``: the ``brake-mol`` command."""

import sys

from brake_mol.cli.main import main

sys.exit(main())
