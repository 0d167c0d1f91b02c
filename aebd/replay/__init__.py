"""Deterministic offline replay of CAN logs through the control cycle (``aebd replay``).

Submodules are imported explicitly: :mod:`aebd.replay.engine` (clock rules, the loop),
:mod:`aebd.replay.compare` (logged vs replayed outputs), :mod:`aebd.replay.runner`
(one file, end to end).
"""
