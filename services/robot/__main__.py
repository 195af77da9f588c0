"""``python -m services.robot``: run the robot service."""

import sys

from services.robot.service import main

if __name__ == "__main__":
    sys.exit(main())
