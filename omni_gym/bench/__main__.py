"""``python -m omni_gym.bench``: the throughput benchmark (see :mod:`omni_gym.bench.main`)."""

import sys

from omni_gym.bench.main import main

if __name__ == "__main__":  # not when a worker process re-imports this module
    sys.exit(main())
