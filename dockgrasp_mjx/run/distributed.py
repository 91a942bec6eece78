"""Several processes (one per host, or per GPU) in one training run: `jax.distributed` set-up and
which process writes the run folder.

  # host 0 (also the coordinator)           # host 1
  python train.py --preset fast \\           python train.py --preset fast \\
    --coordinator-address host0:12345 \\       --coordinator-address host0:12345 \\
    --num-processes 2 --process-id 0          --num-processes 2 --process-id 1

Every process runs the same program on the same config and seed. After `initialize`,
`jax.devices()` lists the devices of all processes; the Trainer's mesh spans them, each process
steps the environments and holds the replay shards of its own devices, and XLA averages the
gradients over all of them. The initial state is built from the seed on every process (identical
values, so `jax.device_put` onto the global sharding is valid). Process 0 alone writes
config.json, metrics.jsonl, TensorBoard events, the exported policy and the final evaluation;
every process takes part in saving and restoring orbax checkpoints (each writes its replay shards),
so the run folder must be on a file system all processes see. A Ctrl-C on any process stops all of
them after the current epoch (the stop flag is gathered every epoch).

`--coordinator-address auto` lets jax detect the cluster (SLURM, Open MPI, Cloud TPU). On the CPU
the cross-process collectives use gloo; tests/test_distributed.py runs two CPU processes against a
one-process, two-device run of the same seed.
"""

from __future__ import annotations

import dataclasses

import jax
import numpy as np


@dataclasses.dataclass(frozen=True)
class DistributedArgs:
  """Multi-process training (all three empty/1/0: a single process)."""

  coordinator_address: str | None = None
  """host:port of process 0, the same on every process; 'auto' to let jax detect the cluster"""
  num_processes: int = 1
  """number of processes in the run"""
  process_id: int = 0
  """this process's index, 0 .. num_processes - 1 (process 0 writes the run folder)"""

  def validate(self) -> None:
    if self.num_processes < 1:
      raise ValueError(f"--num-processes must be >= 1, got {self.num_processes}")
    if not 0 <= self.process_id < self.num_processes:
      raise ValueError(
        f"--process-id must be in 0..{self.num_processes - 1}, got {self.process_id}"
      )
    if self.num_processes > 1 and not self.coordinator_address:
      raise ValueError(
        "several processes need --coordinator-address HOST:PORT (process 0's "
        "address, the same on every process) or --coordinator-address auto"
      )
    addr = self.coordinator_address
    if addr and addr != "auto" and (":" not in addr or not addr.rsplit(":", 1)[1].isdigit()):
      raise ValueError(f"--coordinator-address must be HOST:PORT or auto, got {addr!r}")

  @property
  def enabled(self) -> bool:
    return self.coordinator_address is not None


def initialize(args: DistributedArgs) -> None:
  """Starts jax.distributed when asked to; call before anything touches a jax device."""
  args.validate()
  if not args.enabled:
    return
  # Cross-process collectives on XLA:CPU (ignored by the GPU backend, which uses NCCL).
  jax.config.update("jax_cpu_collectives_implementation", "gloo")
  if args.coordinator_address == "auto":
    jax.distributed.initialize()
  else:
    jax.distributed.initialize(
      args.coordinator_address, num_processes=args.num_processes, process_id=args.process_id
    )


def is_primary() -> bool:
  """True on the process that writes files (process 0; always True in a single process)."""
  return jax.process_index() == 0


def barrier(name: str) -> None:
  """Waits until every process reaches the barrier `name` (no-op in a single process)."""
  if jax.process_count() > 1:
    from jax.experimental import multihost_utils

    multihost_utils.sync_global_devices(name)


def any_process(flag: bool) -> bool:
  """True if `flag` is True on any process (all processes must call it)."""
  if jax.process_count() == 1:
    return bool(flag)
  from jax.experimental import multihost_utils

  return bool(np.any(multihost_utils.process_allgather(np.array(flag, dtype=np.int32))))
