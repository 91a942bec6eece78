#!/usr/bin/env bash
# Device-machine runs, in stages so each call stays under the 10-minute limit:
#   bash benchmarks/h100_session.sh OUT train   # fast-preset training to 93% (seed 0)
#   bash benchmarks/h100_session.sh OUT seeds   # seeds 1-2 in one vmapped sweep, their policies
#   bash benchmarks/h100_session.sh OUT seedpair  # two 3-seed `cpu`-network sweeps side by side
#   bash benchmarks/h100_session.sh OUT oneshot   # seedpair, then 1000-episode evals of the shipped
#                                               # policy and the better sweep's members
#   bash benchmarks/h100_session.sh OUT shipped # the shipped policy, 1000 eps x 3 sea states, mbzirc + regular
#   bash benchmarks/h100_session.sh OUT evals   # 1000 episodes x 3 sea states x 2 wave models, 3 seeds
#   bash benchmarks/h100_session.sh OUT evalbench  # eval_throughput: 3000 episodes, cold and compiled
#   bash benchmarks/h100_session.sh OUT breakdown  # step_breakdown: the env step's parts, 4 vs 8 iterations, TF32
#   bash benchmarks/h100_session.sh OUT budgets # evalbench, then C MuJoCo vs MJX at 16384 envs, then the breakdown (one call)
#   bash benchmarks/h100_session.sh OUT profile6  # issue #6 in one call: C MuJoCo vs MJX at 16384 envs, the
#                                               # step's parts, solver variants, one training epoch
#   bash benchmarks/h100_session.sh OUT bench   # env and physics (MJX vs C MuJoCo on the host) throughput
#   bash benchmarks/h100_session.sh OUT brax    # brax's SAC on our env, fast-preset size, 3M env steps
#   bash benchmarks/h100_session.sh OUT trainbench  # train_throughput: env/gradient steps/s vs envs x updates
#   bash benchmarks/h100_session.sh OUT waves   # wave-aware training (fast_waves_mbzirc), seed 0
#   bash benchmarks/h100_session.sh OUT wavefit   # 3 static seeds, then each fine-tuned under waves
#   bash benchmarks/h100_session.sh OUT waveshort # the shipped run fine-tuned under waves (3 seeds) + 1000-ep eval, one call
#   bash benchmarks/h100_session.sh OUT determinism # eval_throughput x3 calls, then with deterministic GPU ops
#   bash benchmarks/h100_session.sh OUT evalwave  # eval_throughput cold and cached, then waveshort (one call)
#   bash benchmarks/h100_session.sh OUT waveall   # waveshort, then waveshorteval on its members (one call)
#   bash benchmarks/h100_session.sh OUT cpuwaves  # eval_throughput cold + cached, then the ablation of CPU-trained wave members
#   bash benchmarks/h100_session.sh OUT ablate1000 # issue #7: spectral-trained vs static, 1000 eps per condition (CONDS)
#   bash benchmarks/h100_session.sh OUT specwaves # cpuwaves for the spectral-trained members, then C MuJoCo vs MJX
#   bash benchmarks/h100_session.sh OUT waveablate # waveshorteval, then C MuJoCo vs MJX and the breakdown
#   bash benchmarks/h100_session.sh OUT waveshorteval # waveshort's members beside the static ones: spectral 3-4, current
#   bash benchmarks/h100_session.sh OUT waveeval  # their 1000-episode ablation (tgz from wavefit)
#   bash benchmarks/h100_session.sh OUT f32     # float32 physics: scripted 1000 eps (vs the CPU's),
#                                               # shipped-policy eval timing (mbzirc, then regular
#                                               # with the baseline), env throughput
set -uo pipefail
out=${1:?out dir}; stage=${2:?train|bench}
mkdir -p "$out"
export PYTHONUNBUFFERED=1
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader | tee -a "$out/gpu.txt"
quiet() { grep -v -e 'Failed to import' | tr '\r' '\n' | grep -v -E '^ *[0-9]+%\|' ; }
# shipped_eval TIMEOUT NAME WAVE_MODEL [FLAGS]: the shipped policy, 1000 episodes x sea states
# 0-2, table to stdout, JSON to $out/NAME_WAVE_MODEL.json.
shipped_eval() {
  timeout "$1" python eval.py policy --episodes 1000 --wave-model "$3" "${@:4}" \
    --json "$out/$2_$3.json" 2>&1 | quiet | tail -7
}
# left: seconds until $end (set by a stage), at least 1 (a timeout for the next step)
left() { echo $(( end - SECONDS > 1 ? end - SECONDS : 1 )); }
# eval_speed TIMEOUT [FLAGS]: benchmarks/eval_throughput.py, the shipped policy's 1000 episodes x
# sea states 0-2 of 30 s, cold and compiled (issue #5 item 6), a JSON line to $out/results.jsonl
eval_speed() {
  timeout "$1" python benchmarks/eval_throughput.py --episodes 1000 "${@:2}" \
    --json "$out/results.jsonl" 2>&1 | quiet | tail -4
}
# cold_and_cached T1 T2: eval_speed in a fresh process with an empty compilation cache (timeout
# T1), then in another with the cache the first left (T2): a fresh machine, then a later eval.py
cold_and_cached() {
  rm -rf /tmp/jcache
  eval_speed "$1" --compile-cache /tmp/jcache
  eval_speed "$2" --compile-cache /tmp/jcache
}
# policies_eval [FLAGS]: the run folders in $pol side by side, 1000 episodes per condition
# (EPISODES, for a CPU dry run), no baseline, cut at $end
policies_eval() {
  timeout $(left) python eval.py policy --checkpoint $pol --episodes ${EPISODES:-1000} --no-baseline "$@" \
    2>&1 | quiet | tail -12
}
# host_vs_mjx: C MuJoCo on all the host's cores beside MJX at 16384 envs, then the 16384-env step
# breakdown (issue #6 items 1 and 4), each cut at $end
host_vs_mjx() {
  timeout $(left) python benchmarks/physics_throughput.py --envs 16384 \
    --json "$out/results.jsonl" 2>&1 | quiet | tail -8
  timeout $(left) python benchmarks/step_breakdown.py --envs 16384 --json "$out/results.jsonl" \
    2>&1 | quiet | tail -8
}
case "$stage" in
  train)
    # SIGINT: the run saves and exports its policy after the current epoch (train_loop.StopRequest)
    timeout -s INT -k 60 ${TRAIN_S:-300} python train.py --preset fast --out /tmp/run_fast --final-eval-episodes 0 \
      --max-env-steps ${MAX_STEPS:-6000000} 2>&1 | quiet | tail -25
    tar -C /tmp/run_fast -czf "$out/run_fast.tgz" --exclude checkpoints --exclude tb .
    ;;
  seeds)
    # --max-wall-s stops after the epoch that passes it and still exports every member's policy
    timeout -s INT -k 60 $(( ${TRAIN_S:-420} + 90 )) python train.py sweep --preset ${SWEEP_PRESET:-fast} \
      --seeds ${SEEDS:-1-2} --out /tmp/sweep --max-wall-s ${TRAIN_S:-420} \
      --max-env-steps ${MAX_STEPS:-8000000} --target-success ${TARGET:-0.93} 2>&1 | quiet | tail -8
    tar -C /tmp/sweep -czf "$out/sweep.tgz" .
    ;;
  seedpair)
    # Two 3-seed sweeps with the `cpu` preset's networks side by side on the one GPU: at these
    # sizes the env step is latency-bound (~45 ms per control step at <= 1024 envs, session 1), so
    # A uses 1024 envs x 64 updates and B 256 envs x 32 updates per step; the scripted float32
    # check runs beside them (its timing is therefore not clean).
    export XLA_PYTHON_CLIENT_MEM_FRACTION=0.3
    sw="python train.py sweep --preset cpu --seeds ${SEEDS:-0-2} --max-wall-s ${TRAIN_S:-330} \
        --target-success ${TARGET:-0.98} --max-env-steps 40000000"
    timeout -k 30 $(( ${TRAIN_S:-330} + 120 )) $sw --num-envs 1024 --updates-per-step 64 \
      --replay-size 2000000 --out /tmp/sA > /tmp/sA.log 2>&1 &
    timeout -k 30 $(( ${TRAIN_S:-330} + 120 )) $sw --num-envs 256 --updates-per-step 32 \
      --replay-size 1000000 --out /tmp/sB > /tmp/sB.log 2>&1 &
    timeout 200 python eval.py scripted --sea-states 0 1 2 --episodes ${SCRIPTED_EPS:-1000} \
      --wave-model mbzirc --static --json "$out/scripted_f32.json" 2>&1 | quiet | tail -9
    wait
    for r in sA sB; do
      quiet < /tmp/$r.log | tail -6 > "$out/$r.txt"; cat "$out/$r.txt"
      tar -C /tmp/$r -czf "$out/$r.tgz" .
    done
    ;;
  oneshot)
    # Everything in one call (the machine is released 30 s after a call): seedpair, then 1000
    # episodes x sea states 0-2 of the shipped policy and of the better sweep's three members under
    # mbzirc and regular waves, each eval cut at DEADLINE_S from the start.
    end=$(( SECONDS + ${DEADLINE_S:-560} ))
    bash "$0" "$out" seedpair
    best=$(python - <<'PY'
import csv
m = {r: float(next(csv.DictReader(open(f"/tmp/{r}/summary.csv")))["success_mean"])
     for r in ("sA", "sB") if __import__("os").path.exists(f"/tmp/{r}/summary.csv")}
print(max(m, key=m.get) if m else "none")
PY
)
    echo "best sweep: $best"
    # The shipped policy first (its 1000 x 3 mbzirc episodes alone: the timing of the results issue),
    # then regular waves with the baseline, then the sweep's members.
    shipped_eval $(left) shipped mbzirc --no-baseline
    shipped_eval $(left) shipped regular
    [ "$best" = none ] && exit 0
    pol="/tmp/$best/member_00 /tmp/$best/member_01 /tmp/$best/member_02"
    timeout $(left) python eval.py policy --checkpoint $pol --episodes 1000 \
      --wave-model mbzirc --no-baseline --json "$out/members_mbzirc.json" 2>&1 | quiet | tail -12
    timeout $(left) python eval.py policy --checkpoint $pol --episodes 1000 \
      --wave-model regular --no-baseline --json "$out/members_regular.json" 2>&1 | quiet | tail -12
    ;;
  shipped)
    # The shipped policy alone, 1000 episodes x sea states 0-2: mbzirc (the eval timing of the
    # results issue), then regular waves with the scripted baseline.
    shipped_eval ${EVAL_S:-170} shipped mbzirc --no-baseline
    shipped_eval ${EVAL2_S:-220} shipped regular
    ;;
  evals)
    for wm in mbzirc regular; do
      python eval.py policy --checkpoint ${POLICIES:?} --episodes 1000 --wave-model $wm \
        --json "$out/policies_$wm.json" --md "$out/policies_$wm.md" 2>&1 | quiet | tail -8
    done
    ;;
  evalbench)
    # issue #5 item 6: 1000 episodes x sea states 0-2 of 30 s, cold (fresh process, empty
    # compilation cache) and compiled; then a fresh process with the cache that run left
    # (eval.py's default: a later evaluation on the same machine)
    cold_and_cached ${EVAL_S:-200} ${EVAL_S:-200}
    # the same with XLA's default GPU autotuning (level 4; eval.py turns it off), no cache
    XLA_FLAGS=--xla_gpu_autotune_level=4 eval_speed ${EVAL_S:-200}
    ;;
  breakdown)
    # issue #6 item 4: where the 16384-env step's time goes, and what session 3's float32
    # products and session 6's 8 solver iterations each cost (the budget was missed by 32%)
    p="python benchmarks/step_breakdown.py --envs ${BD_ENVS:-16384} --json $out/results.jsonl"
    timeout 240 $p 2>&1 | quiet | tail -8
    timeout 120 $p --parts env_step forward --iterations 4 2>&1 | quiet | tail -3
    timeout 120 $p --parts env_step forward --precision default 2>&1 | quiet | tail -3
    ;;
  budgets)
    # One short call for issues #5 item 6 and #6 items 1 and 4: eval_throughput cold (empty
    # compilation cache) and from the cache it left, then C MuJoCo on all the host's cores beside
    # MJX at 16384 envs, then the breakdown, then eval_throughput with XLA's GPU autotuning (no
    # cache); each cut at DEADLINE_S.
    end=$(( SECONDS + ${DEADLINE_S:-560} ))
    rm -rf /tmp/jcache
    for i in 1 2; do eval_speed $(left) --compile-cache /tmp/jcache; done
    host_vs_mjx
    XLA_FLAGS=--xla_gpu_autotune_level=4 eval_speed $(left)
    ;;
  profile6)
    # Issue #6 items 1, 2 and 4 in one call, each part cut at DEADLINE_S: C MuJoCo on all the
    # host's cores beside MJX at 16384 envs; where the env step's time goes (solver = forward -
    # smooth; collision and constraint rows = position); the env step with other solver caps
    # (session 15's ls_iterations 8 -> 4 before/after; cheaper ones whose physics is unchecked);
    # one `fast`-preset training epoch.
    end=$(( SECONDS + ${DEADLINE_S:-570} ))
    # P6_ENVS / P6_TRAIN_ENVS: smaller sizes for a CPU dry run
    timeout $(left) python benchmarks/physics_throughput.py --envs ${P6_ENVS:-16384} \
      --json "$out/results.jsonl" 2>&1 | quiet | tail -8
    bd="python benchmarks/step_breakdown.py --envs ${P6_ENVS:-16384} --target-s 2 --json $out/results.jsonl"
    # --ls-iterations 8: the MJCF's line-search cap before session 15 (the before of its fix; the
    # after is the breakdown's env_step and forward)
    echo "variant: --ls-iterations 8"; timeout $(left) $bd --parts env_step forward --ls-iterations 8 \
      2>&1 | quiet | tail -3
    timeout $(left) $bd --parts env_step forward smooth position collision control hull_xfrc \
      2>&1 | quiet | tail -8
    for v in "--tolerance 1e-6" "--iterations 4" "--ls-iterations 2"; do
      echo "variant: $v"; timeout $(left) $bd --parts env_step forward $v 2>&1 | quiet | tail -3
    done
    timeout $(left) python benchmarks/train_throughput.py --preset fast --envs ${P6_TRAIN_ENVS:-2048} --updates 16 \
      --epochs 1 --json "$out/results.jsonl" 2>&1 | quiet | tail -6
    echo "triton gemm:"; XLA_FLAGS=--xla_gpu_triton_gemm_any=true timeout $(left) $bd --parts env_step \
      2>&1 | quiet | tail -3
    ;;
  bench)
    python benchmarks/env_throughput.py --envs 1024 4096 8192 16384 --json "$out/results.jsonl" 2>&1 | quiet
    python benchmarks/physics_throughput.py --envs ${PHYS_ENVS:-4096 16384} --json "$out/results.jsonl" 2>&1 | quiet | tail -20
    ;;
  brax)
    timeout ${TRAIN_S:-540} python benchmarks/brax_sac.py --env-steps ${MAX_STEPS:-3000000} --no-ours \
      --json "$out/results.jsonl" 2>&1 | quiet | tail -20
    ;;
  trainbench)
    python benchmarks/train_throughput.py --preset fast --envs 1024 2048 4096 --updates 16 64 \
      --epochs 1 --json "$out/results.jsonl" 2>&1 | quiet | tail -10
    ;;
  f32)
    timeout 150 python eval.py scripted --sea-states 0 1 2 --episodes 1000 --wave-model mbzirc --static \
      --json "$out/scripted_f32.json" 2>&1 | quiet | tail -9
    shipped_eval 170 policy_f32 mbzirc --no-baseline
    shipped_eval 200 policy_f32 regular
    timeout 170 python benchmarks/env_throughput.py --envs 4096 16384 --json "$out/results.jsonl" 2>&1 | quiet | tail -12
    ;;
  wavefit)
    # Issue #7's ablation, call 1 of 2: three static seeds (seedpair's run B, stopped at its
    # target or TRAIN_S), then each fine-tuned under mbzirc 0-2 waves and a 0-0.5 m/s drifting
    # current for the rest of DEADLINE_S (`sweep --init-from`: member i from static member i). Returns
    # static.tgz and waves.tgz (policies + SAC states); `waveeval` evaluates them.
    # The wave sweep gets what is left of DEADLINE_S (its last epoch and export: ~40 s margin).
    end=$(( SECONDS + ${DEADLINE_S:-560} ))
    sw="python train.py sweep --seeds ${SEEDS:-0-2} --num-envs 256 --updates-per-step 32 \
        --replay-size 1000000 --max-env-steps 40000000"
    timeout -k 30 $(( ${TRAIN_S:-170} + 120 )) $sw --preset cpu --max-wall-s ${TRAIN_S:-170} \
      --target-success 0.98 --out /tmp/static 2>&1 | quiet | tail -4
    tar -C /tmp/static -czf "$out/static.tgz" .
    wave_s=$(( end - SECONDS - 40 )); [ $wave_s -gt ${WAVE_S:-400} ] && wave_s=${WAVE_S:-400}
    echo "wave fine-tuning: --max-wall-s $wave_s"
    timeout -s INT -k 20 $(( end - SECONDS )) $sw --preset cpu_waves_mbzirc --max-wall-s $wave_s \
      --target-success 2 --init-from /tmp/static --out /tmp/waves 2>&1 | quiet | tail -4
    tar -C /tmp/waves -czf "$out/waves.tgz" .
    ;;
  waveshort)
    # Issue #7 in one call: the shipped policy's own SAC state (policies/static_sac_cpu/
    # checkpoints) fine-tuned under mbzirc 0-2 waves and a 0-0.5 m/s drifting current, three seeds
    # (`sweep --init-from RUN`) per preset in WAVE_PRESETS, the sweeps side by side (at 256 envs
    # the GPU is latency-bound), then 1000 episodes x mbzirc 0-2 of every member (the shipped
    # policy's own: docs/h100_session7). The sweeps stop at WAVE_S; the eval gets the rest.
    end=$(( SECONDS + ${DEADLINE_S:-560} ))
    presets=(${WAVE_PRESETS:-cpu_waves_mbzirc cpu_waves_mbzirc_30s})
    export XLA_PYTHON_CLIENT_MEM_FRACTION=$(python3 -c "print(round(0.9/${#presets[@]}, 2))")
    for p in "${presets[@]}"; do
      timeout -s INT -k 20 $(( ${WAVE_S:-330} + 60 )) python train.py sweep --seeds ${SEEDS:-0-2} \
        --num-envs ${WAVE_ENVS:-256} --updates-per-step 32 --replay-size 1000000 --max-env-steps 40000000 \
        --preset $p --max-wall-s ${WAVE_S:-330} --target-success 2 \
        --init-from policies/static_sac_cpu --out /tmp/waves/$p > /tmp/waves_$p.log 2>&1 &
    done
    wait
    for p in "${presets[@]}"; do echo "== $p"; quiet < /tmp/waves_$p.log | tail -4; done
    unset XLA_PYTHON_CLIENT_MEM_FRACTION
    tar -C /tmp/waves -czf "$out/waves.tgz" --exclude checkpoints .
    pol="$(ls -d /tmp/waves/*/member_0? | tr '\n' ' ')"
    policies_eval --wave-model mbzirc --json "$out/ablation_mbzirc.json"
    ;;
  determinism)
    # Session 9: on the H100 repeated calls of one compiled evaluation disagreed (eval_throughput's
    # check). The same with XLA's deterministic GPU ops: do they agree, and at what cost?
    eval_speed 200 --repeats 3
    XLA_FLAGS=--xla_gpu_deterministic_ops=true eval_speed 200 --repeats 3
    ;;
  evalwave)
    # Two issues in one call when device time is short: #5 item 6 (eval_throughput, cold with an
    # empty compilation cache, then a fresh process with the cache it left), then `waveshort` in
    # what is left of DEADLINE_S (WAVE_S of fine-tuning).
    end=$(( SECONDS + ${DEADLINE_S:-565} ))
    cold_and_cached 130 90
    ws=$(( $(left) - 200 )); [ $ws -gt ${WAVE_S:-240} ] && ws=${WAVE_S:-240}  # eval: ~130 s
    echo "wave fine-tuning: --max-wall-s $ws"
    DEADLINE_S=$(left) WAVE_S=$ws bash "$0" "$out" waveshort
    ;;
  waveall)
    # Issue #7 in one call: `waveshort` (the shipped policy fine-tuned under waves, 3 seeds, WAVE_S
    # of training, then their 1000 x mbzirc 0-2), then `waveshorteval` on the members it left in
    # /tmp/waves (spectral 3-4 and the 0.5 m/s current, beside the static policies).
    end=$(( SECONDS + ${DEADLINE_S:-560} ))
    DEADLINE_S=$(( ${DEADLINE_S:-560} - ${ABLATE_S:-215} )) WAVE_S=${WAVE_S:-170} bash "$0" "$out" waveshort
    DEADLINE_S=$(left) bash "$0" "$out" waveshorteval
    ;;
  cpuwaves)
    # One call when device time allows only one: #5 item 6 (eval_throughput cold with an empty
    # compilation cache, then a fresh process with the cache it left), then issue #7's ablation of
    # wave-trained members fine-tuned on the CPU (.whl/waves.tgz: NAME/member_0N): the members and
    # the shipped static policy on mbzirc 0-2, then `waveshorteval` (spectral 3-4, currents, beside the static policies).
    end=$(( SECONDS + ${DEADLINE_S:-555} ))
    rm -rf /tmp/waves
    [ -z "${NO_SPEED:-}" ] && cold_and_cached 130 90  # NO_SPEED=1: the ablation alone
    mkdir -p /tmp/waves && tar -C /tmp/waves -xzf .whl/waves.tgz
    pol="$(ls -d /tmp/waves/${WAVE_PICK:-*}/member_0? | tr '\n' ' ') policies/static_sac_cpu"
    policies_eval --wave-model mbzirc --json "$out/ablation_mbzirc.json"
    DEADLINE_S=$(( $(left) - ${BENCH_S:-0} )) bash "$0" "$out" waveshorteval
    # BENCH_S > 0: keep that much for #6's C MuJoCo vs MJX (an `if`, so BENCH_S=0 exits 0)
    if [ "${BENCH_S:-0}" -gt 0 ]; then host_vs_mjx; fi
    ;;
  ablate1000)
    # Issue #7's ablation, 1000 episodes per condition, in the order CONDS names (default
    # "spectral mbzirc cur05 cur025"; two calls: the second passes what the first did not reach):
    # the spectral-trained members (.whl/waves.tgz), the three static GPU seeds and the shipped
    # static policy. A condition starts only if more than MIN_S (default 150) s of DEADLINE_S
    # are left, so none is cut mid-way (its JSON would be lost); then C MuJoCo vs MJX if
    # BENCH_S (default 0) > 0.
    end=$(( SECONDS + ${DEADLINE_S:-560} - ${BENCH_S:-0} ))
    [ -d /tmp/waves ] || { mkdir -p /tmp/waves && tar -C /tmp/waves -xzf .whl/waves.tgz; }
    pol="$(ls -d /tmp/waves/${WAVE_PICK:-cpu_waves_spectral_30s}/member_0? ${STATIC_POL-policies/static_sac_gpu_3seeds/seed_0?} | tr '\n' ' ') policies/static_sac_cpu"
    cur="--current-drift-rad 0.5 --current-random-direction"
    for c in ${CONDS:-spectral mbzirc cur05 cur025}; do
      [ $(left) -gt ${MIN_S:-150} ] || { echo "skip $c: $(left) s left"; continue; }
      t0=$SECONDS
      case $c in
        spectral) policies_eval --wave-model spectral --sea-states ${SPECTRAL_SS:-1 2 3 4} --json "$out/ablation_spectral.json" ;;
        mbzirc) policies_eval --wave-model mbzirc --json "$out/ablation_mbzirc.json" ;;
        cur05) policies_eval --wave-model mbzirc --current 0.5 $cur --json "$out/ablation_current05.json" ;;
        cur025) policies_eval --wave-model mbzirc --current 0.25 $cur --json "$out/ablation_current025.json" ;;
        *) echo "unknown condition $c (spectral|mbzirc|cur05|cur025)"; exit 2 ;;
      esac
      echo "$c took $(( SECONDS - t0 )) s"
    done
    end=$(( end + ${BENCH_S:-0} ))
    if [ "${BENCH_S:-0}" -gt 0 ]; then host_vs_mjx; fi
    ;;
  specwaves)
    # Issue #7, the spectral-trained members (.whl/waves.tgz: cpu_waves_spectral_30s/member_0N)
    # beside the shipped static policy: mbzirc 0-2, spectral 1-4, the currents; then C MuJoCo vs
    # MJX and the breakdown (#6) in the last BENCH_S (default 150) of DEADLINE_S.
    WAVE_PICK=${WAVE_PICK:-cpu_waves_spectral_30s} SPECTRAL_SS=${SPECTRAL_SS:-1 2 3 4} STATIC_POL= \
      NO_SPEED=1 BENCH_S=${BENCH_S:-150} bash "$0" "$out" cpuwaves
    ;;
  waveablate)
    # The call after `evalwave`: `waveshorteval`, then C MuJoCo beside MJX at 16384 envs and the
    # step breakdown (#6 items 1 and 4) in what is left of DEADLINE_S.
    end=$(( SECONDS + ${DEADLINE_S:-565} ))
    DEADLINE_S=$(( ${DEADLINE_S:-565} - ${BENCH_S:-150} )) bash "$0" "$out" waveshorteval
    host_vs_mjx
    ;;
  waveshorteval)
    # waveshort's call 2: `ablate1000` for the members in .whl/waves.tgz (carried back; all of
    # them unless WAVE_PICK), the three static GPU seeds and the shipped static policy, 1000
    # episodes per condition: spectral 3-4, then mbzirc 0-2 with a 0.5 m/s drifting current, then
    # 0.25 m/s if > 100 s are left; cut at DEADLINE_S.
    WAVE_PICK="${WAVE_PICK:-*}" SPECTRAL_SS="${SPECTRAL_SS:-3 4}" CONDS="${CONDS:-spectral cur05 cur025}" \
      MIN_S=${MIN_S:-100} BENCH_S=0 bash "$0" "$out" ablate1000
    ;;
  waveeval)
    # Call 2 of 2: .whl/static.tgz and .whl/waves.tgz (wavefit's, carried back) -> 1000 episodes
    # per condition of the 3 static and 3 wave-trained seeds: mbzirc 0-2, spectral 3-4, and
    # mbzirc 0-2 with a 0.5 m/s drifting current; each eval cut at DEADLINE_S from the start.
    end=$(( SECONDS + ${DEADLINE_S:-560} ))
    for r in static waves; do mkdir -p /tmp/$r && tar -C /tmp/$r -xzf .whl/$r.tgz; done
    pol="$(ls -d /tmp/static/member_0? /tmp/waves/member_0? | tr '\n' ' ')"
    policies_eval --wave-model mbzirc --json "$out/ablation_mbzirc.json"
    policies_eval --wave-model spectral --sea-states 3 4 --json "$out/ablation_spectral34.json"
    policies_eval --wave-model mbzirc --current 0.5 --current-drift-rad 0.5 \
      --current-random-direction --json "$out/ablation_current05.json"
    ;;
  waves)
    timeout -s INT -k 60 ${TRAIN_S:-420} python train.py --preset ${WAVE_PRESET:-fast_waves_mbzirc} \
      --out /tmp/run_waves --final-eval-episodes 0 --max-env-steps ${MAX_STEPS:-8000000} 2>&1 | quiet | tail -25
    tar -C /tmp/run_waves -czf "$out/run_waves.tgz" --exclude checkpoints --exclude tb .
    ;;
esac
