"""Environment throughput benchmark: `python bench/env_throughput.py [N ...]` (same as `robot-drummer bench`)."""

import sys

from robot_drummer.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", "--num-envs", *(sys.argv[1:] or ["64", "256"])]))
