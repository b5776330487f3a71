"""Threads of the solvers: BLAS held to one thread, and the zone stepped ahead on another.

:class:`one_blas_thread` keeps numpy's BLAS to one thread while a solver's own second thread
runs (the node enters it for its whole life); :class:`Lookahead` steps a superposition zone
ahead of the frames on a thread of its own (numba's kernels release the GIL).
"""
from __future__ import annotations

from functools import cache
import threading
from typing import TYPE_CHECKING
import weakref

import numpy as np
from threadpoolctl import ThreadpoolController

if TYPE_CHECKING:
    from .zone import Checkpoint, Zone


@cache
def blas() -> ThreadpoolController:
    """Return the process's one controller of the BLAS and OpenMP thread pools."""
    return ThreadpoolController()


class one_blas_thread:  # noqa: N801 - used as a function: ``with one_blas_thread():``
    """Limit BLAS to one thread within a ``with``, from any number of threads at once.

    The zone's and the frames' products are small: threads cost 10-75 times more on this
    scale on a busy 2-core machine (measured). The limit is the process's: it is set when
    the first ``with`` is entered and lifted when the last one is left, whichever threads
    enter them (the zone steps ahead on a thread of its own, :class:`Lookahead`). The
    libraries are found once, not per call.
    """

    _lock = threading.Lock()
    _held = 0
    _limiter = None

    def __enter__(self):
        cls = type(self)
        with cls._lock:
            if cls._held == 0:
                cls._limiter = blas().limit(limits=1, user_api='blas')
            cls._held += 1
        return self

    def __exit__(self, *exc):
        cls = type(self)
        with cls._lock:
            cls._held -= 1
            if cls._held == 0:
                cls._limiter.restore_original_limits()
                cls._limiter = None


class Lookahead:
    """The zone stepped ahead window by window on a thread of its own, to the passage's end.

    From the zone's current step the thread advances it to each of ``ends`` in turn and
    keeps what the frames of the window that ends there need: the zone's checkpoint and the
    hats' transforms (None while no correction has acted). It keeps ``depth`` of them at
    most, so that it waits while the caller is that far behind. The steps run compiled
    without the GIL, so that on a second core they overlap the frames' assembly and
    whatever the caller does between calls. Until :meth:`join` has returned, nothing else
    may step the zone or read what it steps beyond a step taken: its solution (w, v) up to
    that step, its events up to the checkpoint's count. A Lookahead that is dropped stops
    after its current window.
    """

    def __init__(self, zone: 'Zone', ends, depth: int):
        self._state = state = _Ahead(depth)
        ends = list(ends)
        self._last = ends[-1] if ends else None
        self._thread = threading.Thread(target=state.run, args=(zone, ends), daemon=True,
                                        name='transrad zone lookahead')
        weakref.finalize(self, state.stop)
        self._thread.start()

    def take(self, end: int) -> tuple[Checkpoint, np.ndarray | None]:
        """Return (checkpoint, hats) at step ``end`` once stepped; forget the earlier ones.

        Raises the error the steps met before ``end``, if any.
        """
        state = self._state
        with state.ready:
            state.ready.wait_for(lambda: end in state.kept or state.finished)
            for older in [e for e in state.kept if e < end]:
                del state.kept[older]
            state.ready.notify_all()
            if end in state.kept:
                return state.kept[end]
        self.join()
        raise RuntimeError(f'the lookahead was not asked to step to {end}')

    def last(self) -> tuple[Checkpoint, np.ndarray | None] | None:
        """Return what :meth:`take` gives at the last end once stepped there, else None.

        Does not wait, and forgets nothing.
        """
        state = self._state
        with state.ready:
            return state.kept.get(self._last)

    def join(self, raise_error: bool = True) -> None:
        """Stop after the current window; raise the error the steps met, if ``raise_error``."""
        self._state.stop()
        self._thread.join()
        if raise_error and self._state.error is not None:
            raise self._state.error


class _Ahead:
    """The state a :class:`Lookahead` shares with its thread, which must not hold the former.

    A Lookahead dropped with its owner (the zone does not refer back to its passage) is
    freed, and its finalizer stops the thread.
    """

    def __init__(self, depth: int):
        self.depth = depth
        self.ready = threading.Condition()
        self.kept: dict[int, tuple] = {}
        self.stopped = self.finished = False
        self.error = None

    def stop(self) -> None:
        with self.ready:
            self.stopped = True
            self.ready.notify_all()

    def run(self, zone: 'Zone', ends: list[int]) -> None:
        """Step the zone to each end in turn, keeping what the frames need at each."""
        try:
            for end in ends:
                with self.ready:
                    self.ready.wait_for(lambda: self.stopped or len(self.kept) < self.depth)
                    if self.stopped:
                        return
                zone.advance(end)
                checkpoint = zone.checkpoint()
                hats = zone.hats() if checkpoint.active.any() else None
                with self.ready:
                    self.kept[end] = (checkpoint, hats)
                    self.ready.notify_all()
        except Exception as error:  # noqa: B902 - raised again by take() and join()
            self.error = error
        finally:
            with self.ready:
                self.finished = True
                self.ready.notify_all()
