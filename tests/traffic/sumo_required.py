"""The skip of every SUMO test when the ``traffic`` extra is not installed (with the reason)."""

from __future__ import annotations

import pytest

from hil_sim.traffic import traffic_extra_problem

_PROBLEM = traffic_extra_problem()

#: ``pytestmark = needs_sumo`` in a test module that steps SUMO
needs_sumo = pytest.mark.skipif(_PROBLEM is not None, reason=_PROBLEM or "")
