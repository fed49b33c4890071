"""``python -m taichi_mpm`` = ``taichi-mpm``."""
import sys

from .cli import main

sys.exit(main())
