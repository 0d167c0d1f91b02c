"""Entry point: `python -m tools.vcan_bench ...`."""

from tools.vcan_bench.cli import main

raise SystemExit(main())
