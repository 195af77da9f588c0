"""``python -m services.dialog``: run the dialog service."""

import sys

from services.dialog.service import main

if __name__ == "__main__":
    sys.exit(main())
