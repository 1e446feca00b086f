"""Python's cyclic garbage collector held off during bulk work: :func:`collection_paused`.

A batched pass over a large stage allocates hundreds of thousands of container
objects that live until it ends (prims, op stacks, per-prim lists and dicts).  Each
such allocation counts towards the collector's thresholds, so the collector keeps
scanning everything alive, over and over, and finds nothing to free: on a 20k-prim
mirror, about a sixth of the CPU time.  Reference counting still frees every object
that is not in a cycle the moment it goes; the cycles made meanwhile (a composed stage
is one) wait for the next collection after the pause, which the isolated workers make
right after each job.

The pause nests (the collector comes back when the outermost pause ends), holds across
threads (a count under a lock), and leaves a collector that the caller disabled alone.
"""

from __future__ import annotations

import gc
import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["collection_paused"]

_lock = threading.Lock()
_pauses = 0  #: pauses under way that disabled the collector or found it so disabled


@contextmanager
def collection_paused() -> Iterator[None]:
    """Disable the cyclic collector for the ``with`` block (see the module docstring)."""
    global _pauses
    with _lock:
        if not _pauses and not gc.isenabled():  # disabled by the caller: not ours to turn on
            owned = False
        else:
            owned = True
            _pauses += 1
            gc.disable()
    try:
        yield
    finally:
        if owned:
            with _lock:
                _pauses -= 1
                if not _pauses:
                    gc.enable()
