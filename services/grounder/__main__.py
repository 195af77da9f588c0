"""``python -m services.grounder``: run the grounder service."""

import sys

from services.grounder.service import main

if __name__ == "__main__":
    sys.exit(main())
