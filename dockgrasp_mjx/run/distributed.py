"""Several processes (one per host, or per GPU) in one training run: `jax.distributed` set-up and
which process writes the run folder.

  # host 0 (also the coordinator)           # host 1
  dockgrasp train --preset fast \\           dockgrasp train --preset fast \\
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

import jax
import numpy as np

from dockgrasp_mjx import config


def initialize(args: config.DistributedConfig) -> None:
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
