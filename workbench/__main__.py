"""``python -m workbench``: the ``workbench`` command (:func:`workbench.cli.main`)."""

import sys

from workbench.cli import main

if __name__ == "__main__":
    sys.exit(main())
