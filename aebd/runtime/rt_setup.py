"""Optional real-time setup: SCHED_FIFO, mlockall, pre-faulted memory, the collector off.

Each step degrades to a warning line when the process is not permitted (no CAP_SYS_NICE /
RLIMIT_RTPRIO, no CAP_IPC_LOCK / RLIMIT_MEMLOCK); nothing here raises.

With ``mlock``, after ``mlockall`` the stack and the heap are pre-faulted
(:func:`prefault`): the C stack is touched to :data:`PREFAULT_STACK_BYTES` by a recursion
through C frames, and glibc's malloc is told to keep what it frees (no trimming, no mmap'd
chunks: ``mallopt``) before :data:`PREFAULT_HEAP_BYTES` are allocated, touched and freed,
so that the loop's allocations reuse pages that are already there and locked. What stays
outside: pymalloc's arenas (1 MiB, mmap'd by CPython itself) when the loop needs a new one,
faulted in at once under ``MCL_FUTURE``. :func:`page_faults` counts what the process took.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import gc
import os
import resource

#: Smallest RLIMIT_MEMLOCK under which an unprivileged process still locks its memory.
MIN_MEMLOCK_BYTES = 1 << 30
MCL_CURRENT = 1
MCL_FUTURE = 2
#: glibc ``mallopt`` parameters (malloc.h)
M_TRIM_THRESHOLD = -1
M_MMAP_MAX = -4
#: How much of the C stack and of the heap :func:`prefault` touches.
PREFAULT_STACK_BYTES = 256 * 1024
PREFAULT_HEAP_BYTES = 32 * 1024 * 1024
_PAGE = 4096


def page_faults() -> int:
    """Minor plus major page faults of this process so far."""
    ru = resource.getrusage(resource.RUSAGE_SELF)
    return ru.ru_minflt + ru.ru_majflt


def _libc() -> ctypes.CDLL:
    return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)


def _deep(n: int) -> int:
    """Recurse ``n`` levels through C frames (``sum`` over ``map`` calls back in): each
    level is a new interpreter frame on the C stack, which CPython 3.11 does not use for a
    plain Python call."""
    return n if n <= 0 else sum(map(_deep, (n - 1,)))


def prefault(
    stack_bytes: int = PREFAULT_STACK_BYTES, heap_bytes: int = PREFAULT_HEAP_BYTES
) -> str | None:
    """Touch the stack and the heap now (see the module docstring); a warning on failure."""
    levels = max(1, stack_bytes // 1024)  # about 1 KiB of C stack per level
    with contextlib.suppress(RecursionError):
        _deep(min(levels, 900))
    try:
        libc = _libc()
        mallopt = libc.mallopt
        malloc = libc.malloc
        free = libc.free
    except (OSError, AttributeError) as err:
        return f"cannot pre-fault the heap (not glibc?): {err}"
    mallopt(M_TRIM_THRESHOLD, -1)  # never give freed memory back
    mallopt(M_MMAP_MAX, 0)  # large blocks from the heap too, not mmap
    malloc.restype = ctypes.c_void_p
    free.argtypes = [ctypes.c_void_p]
    block = malloc(ctypes.c_size_t(heap_bytes))
    if not block:
        return f"cannot pre-fault the heap: malloc({heap_bytes}) failed"
    ctypes.memset(block, 0, heap_bytes)  # every page touched
    free(block)
    return None


def set_fifo_priority(priority: int) -> str | None:
    """SCHED_FIFO at ``priority`` (1..99) for this process; a warning text on failure."""
    if priority <= 0:
        return None
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError) as err:
        reason = err.strerror if isinstance(err, OSError) and err.strerror else str(err)
        return f"cannot set SCHED_FIFO priority {priority}: {reason} (running unprivileged)"
    return None


def lock_memory() -> str | None:
    """``mlockall(MCL_CURRENT | MCL_FUTURE)``; a warning text on failure.

    With MCL_FUTURE every later allocation must fit under RLIMIT_MEMLOCK, or it fails (a
    MemoryError in the loop): so an unprivileged process only locks when the limit is
    unlimited or at least :data:`MIN_MEMLOCK_BYTES` (systemd: ``LimitMEMLOCK=infinity``).
    """
    soft, _hard = resource.getrlimit(resource.RLIMIT_MEMLOCK)
    if os.geteuid() != 0 and soft != resource.RLIM_INFINITY and soft < MIN_MEMLOCK_BYTES:
        return (
            f"not locking memory: RLIMIT_MEMLOCK is {soft // 1024} KiB (set LimitMEMLOCK=infinity)"
        )
    try:
        rc = _libc().mlockall(MCL_CURRENT | MCL_FUTURE)
    except (OSError, AttributeError) as err:
        return f"cannot lock memory: {err}"
    if rc != 0:
        errno = ctypes.get_errno()
        return f"cannot lock memory (mlockall): {os.strerror(errno)}"
    return None


def freeze_gc() -> None:
    """Collect now, move everything alive to the permanent generation, stop automatic GC.

    The loop then never pauses for a collection; :func:`collect_outside_loop` is run
    between cycles at a quiet moment (e.g. on reload).
    """
    gc.collect()
    gc.freeze()
    gc.disable()


def collect_outside_loop() -> None:
    """A full collection between cycles (reload, and every few minutes when frozen)."""
    gc.collect()
    gc.freeze()


def setup_realtime(priority: int, mlock: bool, gc_off: bool) -> list[str]:
    """Apply the selected steps; return the warning lines (empty when all went well)."""
    warnings: list[str] = []
    if mlock:
        for w in (lock_memory(), prefault()):
            if w:
                warnings.append(w)
    w = set_fifo_priority(priority)
    if w:
        warnings.append(w)
    if gc_off:
        freeze_gc()
    return warnings
