"""`python -m scarasim.cli ...`: the command line (as `python -m scarasim`)."""

import sys

from .main import main

if __name__ == "__main__":
    sys.exit(main())
