"""``python -m services.perception``: run the perception service."""

import sys

from services.perception.service import main

if __name__ == "__main__":
    sys.exit(main())
