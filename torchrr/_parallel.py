"""What running work units on an executor needs: per-thread warnings, portable results.

:func:`recorded_warnings` records the warnings of the calling thread only, so that work units
running side by side in one process (a thread pool, a Dask worker's threads) each get their
own; :func:`warnings.catch_warnings` swaps process-wide state and is not safe there.
:func:`check_picklable` refuses, with advice, an object that worker processes cannot receive,
and :func:`portable_error` keeps an exception that cannot travel back as its type and text.
"""

from __future__ import annotations

import pickle
import threading
import warnings
from collections.abc import Iterator
from concurrent.futures import Executor, ThreadPoolExecutor
from contextlib import contextmanager
from typing import Any

#: A recorded warning: category, text, file name and line number (all picklable).
Recorded = tuple[type[Warning], str, str, int]

_lock = threading.Lock()
_local = threading.local()
_state: dict[str, Any] = {"depth": 0, "saved": None}


def _route(message, category, filename, lineno, file=None, line=None) -> None:
    """``warnings.showwarning`` while recording: to the thread's log, or to the saved hook."""
    log = getattr(_local, "log", None)
    if log is None:
        saved = _state["saved"]
        hook = warnings._showwarning_orig if saved is None else saved[1]
        hook(message, category, filename, lineno, file, line)
        return
    log.append((_portable_category(category), str(message), filename, lineno))


@contextmanager
def recorded_warnings() -> Iterator[list[Recorded]]:
    """Record every warning of the calling thread (filter ``"always"``), not of others.

    While any thread records, the warning filters are ``"always"`` process-wide (as inside
    :func:`warnings.catch_warnings` with ``simplefilter("always")``); warnings of threads
    that do not record go to the hook that was in place before. The last thread to finish
    restores the filters and the hook. Re-issue the records with
    ``warnings.warn_explicit(text, category, filename, lineno)``.

    Yields:
        The list that collects ``(category, text, filename, lineno)`` records.
    """
    log: list[Recorded] = []
    with _lock:
        if _state["depth"] == 0:
            _state["saved"] = (warnings.filters, warnings.showwarning)
            warnings.filters = list(warnings.filters)
            warnings.simplefilter("always")
            warnings.showwarning = _route
        _state["depth"] += 1
    outer = getattr(_local, "log", None)
    _local.log = log
    try:
        yield log
    finally:
        _local.log = outer
        with _lock:
            _state["depth"] -= 1
            if _state["depth"] == 0:
                warnings.filters, warnings.showwarning = _state["saved"]
                warnings._filters_mutated()
                _state["saved"] = None


def _portable_category(category: type[Warning]) -> type[Warning]:
    """The category itself when it pickles (by reference), else its nearest library base."""
    try:
        pickle.dumps(category)
    except Exception:
        return next(c for c in category.__mro__ if c.__module__ == "builtins")
    return category


def portable_error(err: BaseException | None) -> BaseException | None:
    """``err`` when it survives pickling; otherwise a RuntimeError with its type and text."""
    if err is None:
        return None
    try:
        pickle.loads(pickle.dumps(err))
    except Exception:
        return RuntimeError(f"{type(err).__name__}: {err}")
    return err


def check_picklable(executor: Executor, objects: dict[str, Any]) -> None:
    """Refuse, before any work is sent, an object that the executor's workers cannot receive.

    A :class:`~concurrent.futures.ThreadPoolExecutor` shares the objects and is never
    checked; any other executor (a process pool, a Dask cluster) is assumed to send its
    work units to other processes with :mod:`pickle`.

    Args:
        executor: the executor the work goes to.
        objects: the objects to check, by the name that the message gives them.

    Raises:
        TypeError: naming the object that does not pickle, the reason, and what to do.
    """
    if isinstance(executor, ThreadPoolExecutor):
        return
    for name, obj in objects.items():
        try:
            pickle.dumps(obj)
        except Exception as err:
            raise TypeError(
                f"The {name} ({type(obj).__name__}) cannot be pickled, so the "
                f"{type(executor).__name__} cannot send it to its worker processes: {err}. "
                "Define the functions it holds at module level (a lambda or a function "
                "defined inside another cannot be pickled), or pass a "
                "concurrent.futures.ThreadPoolExecutor, whose threads share it."
            ) from err
