"""``python -m services.cli``: the same as the ``specrepair`` command."""

import sys

from services.cli import main

if __name__ == "__main__":
    sys.exit(main())
