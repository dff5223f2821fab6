"""Start the live dashboard: ``python app.py [--host 127.0.0.1] [--port 8080]``."""

import sys

from orbitland_viz.dashboard.app import main

if __name__ == "__main__":
    sys.exit(main())
