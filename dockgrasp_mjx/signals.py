"""Stopping on request: Ctrl-C (SIGINT) and SIGTERM (what SLURM and batch schedulers send before
preemption) are the same request everywhere.

- `run_interruptibly(fn)` runs fn in a worker thread while the main thread waits in 0.1 s steps,
  so a signal is handled within ~0.1 s even while fn is inside a long compiled call (XLA holds
  Python's signal handling back in the thread that makes it).
- `interrupts_as_keyboard()`: SIGTERM raises KeyboardInterrupt like Ctrl-C (evaluations: the
  conditions done are kept, then exit 130).
- `StopRequest`: the training loop's handler. During set-up (before the first epoch) the first
  signal raises `Interrupted` at once; in the epochs it asks the loop to stop after the current
  epoch and save; a second signal aborts at once (`hard_exit`), keeping the last checkpoint.
- `hard_exit(code)` leaves the process with `code` at once (output flushed) where a worker of
  run_interruptibly still runs, since XLA aborts the process if the interpreter shuts down in the
  middle of one of its calls.

This module imports nothing heavy (no jax).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Callable
from typing import Any

INTERRUPTED = 130  # the shell's code for a command stopped by SIGINT (and here by SIGTERM too)
SIGNALS = (signal.SIGINT, signal.SIGTERM)
_WORKERS: list[threading.Event] = []  # run_interruptibly's workers not yet waited for


class Interrupted(KeyboardInterrupt):
  """A stop signal during set-up: `signame` (SIGINT or SIGTERM) names it."""

  def __init__(self, signame: str):
    super().__init__(signame)
    self.signame = signame


def signal_name(signum: int) -> str:
  return signal.Signals(signum).name


def run_interruptibly(fn: Callable[[], Any]) -> Any:
  """fn() in a daemon thread, the main thread waiting in short steps: a signal's handler runs
  here within ~0.1 s even while fn is inside a long compiled call. fn's exception is raised here.

  The wait is on an Event, not Thread.join: a join that Ctrl-C interrupts marks the thread as
  stopped on Python 3.11 while it still runs (and `hard_exit` must know that it does)."""
  if threading.current_thread() is not threading.main_thread():
    return fn()  # signals reach the main thread only: nothing to wait for here
  box: dict = {}
  finished = threading.Event()

  def target():
    try:
      box["value"] = fn()
    except BaseException as e:  # re-raised in the main thread
      box["error"] = e
    finally:
      finished.set()

  _WORKERS.append(finished)
  threading.Thread(target=target, name="dockgrasp-worker", daemon=True).start()
  while not finished.wait(0.1):
    pass
  _WORKERS.remove(finished)
  if "error" in box:
    raise box["error"]
  return box["value"]


def workers_running() -> bool:
  return any(not finished.is_set() for finished in _WORKERS)


def hard_exit(code: int) -> int:
  """Exits the process at once with `code` (os._exit, output flushed) while an abandoned worker
  of run_interruptibly still runs; returns `code` where no worker is left."""
  if workers_running():
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
  return code


@contextlib.contextmanager
def handlers(handler):
  """`handler` for SIGINT and SIGTERM meanwhile (main thread only; elsewhere a no-op)."""
  if threading.current_thread() is not threading.main_thread():
    yield
    return
  old = {s: signal.signal(s, handler) for s in SIGNALS}
  try:
    yield
  finally:
    for s, h in old.items():
      signal.signal(s, h)


def _as_keyboard_interrupt(signum, frame):
  raise KeyboardInterrupt(signal_name(signum))


def interrupts_as_keyboard():
  """SIGTERM (and SIGINT) raise KeyboardInterrupt meanwhile: SIGTERM is handled as Ctrl-C."""
  return handlers(_as_keyboard_interrupt)


class StopRequest:
  """The training loop's signal handling (see the module's doc).

  Attributes:
    requested: the name of the first signal received (None: none yet).
    in_epochs: False during set-up (a signal raises Interrupted), True once the epochs run (a
      signal asks for a stop after the current epoch).
    on_abort: called with the signal's name on a second signal, before the process exits.
  """

  def __init__(self, on_abort: Callable[[str], None] | None = None):
    self.requested: str | None = None
    self.in_epochs = False
    self.on_abort = on_abort

  def _handler(self, signum, frame):
    name = signal_name(signum)
    if self.requested is not None:
      if self.on_abort is not None:
        self.on_abort(name)
      sys.stdout.flush()
      sys.stderr.flush()
      os._exit(INTERRUPTED)
    self.requested = name
    if not self.in_epochs:
      raise Interrupted(name)
    print(
      f"\n{name}: stopping after this epoch and saving (send it again to abort at once)",
      file=sys.stderr,
      flush=True,
    )

  def installed(self):
    return handlers(self._handler)
