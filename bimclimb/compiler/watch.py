"""The geometry kernel in a forked child the compiler watches, so that no element stalls a
compile.

ifcopenshell's kernels hold the GIL while they mesh, and one of them looped for ever on an
open profile traced on a trimmed ellipse (an ``IfcSurfaceOfLinearExtrusion`` in a public
IfcOpenShell test file): nothing in the process can interrupt them.  :func:`watched` runs
the work in a forked child that streams each result back through a pipe; when the child
sends nothing for ``timeout`` seconds, or dies (a kernel crash), it is killed and the work
goes on without the element at fault:

1. first all ``items`` in one call of ``work`` (the kernel meshes a shared representation
   once);
2. after a stall or crash, the items not done yet one call each, the child saying which item
   it starts, so the one at fault is known; it is retried by ``fallback`` (another kernel),
   if given, and else given up with the reason.

Without a stall the results are those of ``work(items)`` in-process, in its order (the map
is the same byte for byte).  Where ``fork`` is missing, or with no timeout, ``work`` runs
in-process, unwatched.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable, Iterable, Sequence
from typing import Any


def watched(
    work: Callable[[Sequence[Any], bool], Iterable[tuple[str, Any]]],
    items: Sequence[Any],
    name: Callable[[Any], str],
    timeout: float | None,
    log: Callable[[], str] | None = None,
) -> tuple[list[tuple[str, Any]], str, dict[str, tuple[str, str | None]]]:
    """Run ``work(items, fallback=False)`` (an iterable of ``(item name, result)``) watched:
    returns its records in order, the text ``log()`` gained in the children (the kernel's
    messages), and ``{item name: (why the first call stopped on it, why the fallback did or
    None)}``.  An item the first call stalls on is tried again with ``work([item],
    fallback=True)`` (its records, if any, are among the others); ``name(item)`` is its name;
    ``timeout``: the seconds a child may send nothing (None or 0: in-process, unwatched)."""
    from .parallel import can_fork

    if not timeout or timeout <= 0 or not can_fork():
        before = log() if log else ""
        records = list(work(items, False))
        return records, _gained(log() if log else "", before), {}
    records: list[tuple[str, Any]] = []
    texts: list[str] = []
    given_up: dict[str, tuple[str, str | None]] = {}
    done: set[str] = set()  # items with a record, or finished by a child of single items
    blamed: set[str] = set()  # items a child of this phase stopped on
    pending, single, fallback, retry = list(items), False, False, []
    while pending or retry:
        if not pending:  # the fallback phase: the items the first kernel stopped on
            pending, retry, single, fallback, blamed = retry, [], True, True, set()
        got, text, stop, finished = _child(work, pending, name, single, fallback, timeout, log)
        texts.append(text)
        records.extend(got)
        done.update(r[0] for r in got)
        done.update(finished)
        if stop is None:
            pending = []
            continue
        at, why = stop
        if at is not None and at not in done:
            if fallback:
                given_up[at] = (given_up[at][0], why)
            else:
                retry.append(next(i for i in pending if name(i) == at))
                given_up[at] = (why, None)
            blamed.add(at)
        pending = [i for i in pending if name(i) not in done and name(i) not in blamed]
        single = True
    return records, "".join(texts), given_up


def _gained(now: str, before: str) -> str:
    """What a log gained since ``before`` (ifcopenshell's empties when read: then all of it)."""
    return now.removeprefix(before)


def _child(work, items, name, single: bool, fallback: bool, timeout: float, log):
    """One watched child over ``items``: (its records, its log text, None when it finished,
    else (the item it was on or None, why it stopped), the items it finished one by one)."""
    from multiprocessing import Pipe

    reader, writer = Pipe(duplex=False)
    pid = os.fork()
    if pid == 0:  # the child: stream, then leave without running the parent's exit handlers
        status = 1
        try:
            reader.close()
            before = log() if log else ""
            for chunk in ([[i] for i in items] if single else [items]):
                if single:
                    writer.send(("start", name(chunk[0])))
                for rec in work(chunk, fallback):
                    writer.send(("record", rec))
                if single:
                    now = log() if log else ""
                    writer.send(("log", _gained(now, before)))
                    before = now
            if not single:
                writer.send(("log", _gained(log() if log else "", before)))
            writer.send(("end", None))
            status = 0
        except BaseException:  # noqa: BLE001, S110 - the parent sees the pipe close
            pass
        finally:
            os._exit(status)
    writer.close()
    records: list[tuple[str, Any]] = []
    texts: list[str] = []
    current = None
    stop = None
    finished: list[str] = []
    try:
        while True:
            if not reader.poll(timeout):
                stop = (current, f"the geometry kernel did not finish it within {timeout:g} s")
                break
            try:
                kind, value = reader.recv()
            except (EOFError, OSError):
                stop = (current, "the geometry kernel crashed on it")
                break
            if kind == "record":
                records.append(value)
            elif kind == "start":
                current = value
            elif kind == "log":
                texts.append(value)
                if current is not None:  # the single item's end
                    finished.append(current)
                    current = None
            else:  # "end"
                break
    finally:
        reader.close()
        if stop is not None:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        _reap(pid, wait=stop is not None)
    return records, "".join(texts), stop, finished


#: children that had sent everything but not yet exited (reaped at the next call)
_exiting: list[int] = []


def _reap(pid: int, wait: bool) -> None:
    """Collect ``pid``'s exit (waiting for it when ``wait``; else later: a child that has sent
    everything takes a few milliseconds more to unmap its copy of the process) and that of
    earlier children that have exited since."""
    for old in list(_exiting):
        try:
            if os.waitpid(old, os.WNOHANG)[0]:
                _exiting.remove(old)
        except ChildProcessError:
            _exiting.remove(old)
    try:
        if wait:
            os.waitpid(pid, 0)
        elif os.waitpid(pid, os.WNOHANG)[0] == 0:
            _exiting.append(pid)
    except ChildProcessError:
        pass
