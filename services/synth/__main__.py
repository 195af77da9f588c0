"""``python -m services.synth``: run the synth service."""

import sys

from services.synth.service import main

if __name__ == "__main__":
    sys.exit(main())
