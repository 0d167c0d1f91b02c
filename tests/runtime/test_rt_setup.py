"""Real-time setup: the pre-faulted heap and stack (counted in page faults, not in time)."""

from __future__ import annotations

import ctypes.util

import pytest

from aebd.runtime import rt_setup


@pytest.mark.skipif(ctypes.util.find_library("c") is None, reason="needs a C library")
def test_after_prefault_the_heap_hands_out_pages_already_there() -> None:
    assert rt_setup.prefault(heap_bytes=8 * 1024 * 1024) is None
    before = rt_setup.page_faults()
    block = bytearray(4 * 1024 * 1024)  # from malloc: the pre-faulted, untrimmed heap
    block[::4096] = b"\x01" * len(block[::4096])
    taken = rt_setup.page_faults() - before
    del block
    assert taken < 64  # 1,024 pages touched; a fresh mapping would fault on each


def test_the_stack_recursion_goes_through_c_frames_and_returns() -> None:
    assert rt_setup._deep(300) == 0
