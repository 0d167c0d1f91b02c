"""``python -m aebd``."""

import sys

from aebd.cli import main

sys.exit(main())
