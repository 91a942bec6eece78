#!/usr/bin/env bash
# Device-machine runs, in stages so each call stays under the 10-minute limit:
#   bash benchmarks/h100_session.sh OUT train   # fast-preset training to 93% + scripted baseline table
#   bash benchmarks/h100_session.sh OUT bench   # env and physics throughput at 1024..16384 envs
set -uo pipefail
out=${1:?out dir}; stage=${2:?train|bench}
mkdir -p "$out"
export PYTHONUNBUFFERED=1
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader | tee -a "$out/gpu.txt"
quiet() { grep -v -e 'Failed to import' | tr '\r' '\n' | grep -v -E '^ *[0-9]+%\|' ; }
case "$stage" in
  train)
    python train.py --preset fast --out /tmp/run_fast --max-env-steps ${MAX_STEPS:-12000000} 2>&1 | quiet | tail -25
    tar -C /tmp/run_fast -czf "$out/run_fast.tgz" --exclude checkpoints --exclude tb .
    python eval.py scripted --sea-states 0 1 2 --episodes 1000 --json "$out/scripted.json" 2>&1 | quiet | tail -10
    ;;
  bench)
    python benchmarks/env_throughput.py --envs 1024 4096 8192 16384 --json "$out/results.jsonl" 2>&1 | quiet
    python benchmarks/physics_throughput.py --envs 1024 4096 8192 16384 --json "$out/results.jsonl" 2>&1 | quiet | tail -20
    ;;
esac
