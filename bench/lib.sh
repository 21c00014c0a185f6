# Shared by the bench drivers (sourced, not run): progress steps, short hashes for cache stamps,
# the machine line every results file carries, a private DDS domain per run, and the data and stage
# caches keyed on their real inputs (issue #14), shipped stage outputs included.
# shellcheck shell=bash

# "==> [HH:MM:SS] what": one line per step of a long run.
step() { printf '\n==> [%s] %s\n' "$(date +%H:%M:%S)" "$*"; }

# First 16 hex digits of a file's SHA-256 (cache stamps, results headers).
sha16() { sha256sum "$1" | cut -c1-16; }

# "2-core Debian GNU/Linux 12 (bookworm), <CPU model>, 23 GiB, no GPU".
machine_line() {
  local os cpu gib
  os=$(. /etc/os-release && echo "$PRETTY_NAME")
  cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)
  gib=$(free -g | awk '/Mem:/ {print $2}')
  echo "$(nproc)-core $os, ${cpu:-unknown CPU}, $gib GiB, no GPU"
}

# A DDS domain in [first, first + count): benchmark servers stay off the test suites' 100..149.
random_domain() { echo $(($1 + RANDOM % $2)); }

# ---- caches keyed on their real inputs (callers set B, the build directory) ----

# The drives reloc_sim plans for a preset, seed and arguments ("name:length_m" words; a tenth of a
# second, nothing is simulated), and the drives a generated dataset holds, in the same form.
sim_plan() {  # preset seed args...
  local f rc=0
  f=$(mktemp --suffix .json)
  "$B/tools/sim/reloc_sim" preview --preset "$1" --seed "$2" "${@:3}" --out "$f" > /dev/null 2>&1 &&
    /usr/bin/python3 -c "import json,sys; print(' '.join(f\"{t['name']}:{t['length_m']:.1f}\" for t in json.load(open(sys.argv[1]))['traversals']))" "$f" || rc=$?
  rm -f "$f"
  return $rc
}
sim_plan_of() {  # dataset dir
  /usr/bin/python3 -c "import json,sys; print(' '.join(f\"{s['name']}:{s['length_m']:.1f}\" for s in json.load(open(sys.argv[1]))['sequences']))" "$1/dataset.json" 2>/dev/null
}

# reloc_sim generate into DIR, skipped while DIR holds data generated with the same preset, seed
# and arguments whose drives the simulator still plans the same way: a simulator change that moves
# the drives regenerates it, one that leaves them alone does not. SIM_GENERATED: 1 when it ran.
sim_cached() {  # dir preset seed args...
  local dir=$1 stamp="preset=$2 seed=$3 args=${*:4}"
  if [ -f "$dir/dataset.json" ] && [ "$(cat "$dir/.sim-args" 2>/dev/null)" = "$stamp" ] &&
    [ "$(sim_plan_of "$dir")" = "$(sim_plan "${@:2}")" ]; then
    echo "  $(basename "$dir") cached"
    SIM_GENERATED=0
    return
  fi
  rm -rf "${dir:?}"
  "$B/tools/sim/reloc_sim" generate --preset "$2" --seed "$3" --out "$dir" "${@:4}"
  echo "$stamp" > "$dir/.sim-args"
  SIM_GENERATED=1
}

# The resolved config of a `reloc_trainer run` (profile defaults included: a changed default
# retrains too), without what is not an input (where the model goes, how the job runs).
# A stage-1 hash also leaves out the fields only stage 2 reads that came after stage-1 weights were
# shipped (bench/weights): they cannot change stage 1, so they do not retrain it.
STAGE2_ONLY_KEYS=(lfe_context_cells)
config_hash() {  # reloc_trainer-run-args...
  local cfg; cfg=$("$B/trainer/reloc_trainer" run "$@" --print-config |
    grep -v -e '"out":' -e '"resume":' -e '"progress":' -e '"threads":')
  if grep -q '"stage": "1"' <<< "$cfg"; then
    local k; for k in "${STAGE2_ONLY_KEYS[@]}"; do cfg=$(grep -v "\"$k\":" <<< "$cfg"); done
  fi
  sha256sum <<< "$cfg" | cut -c1-16
}

# `reloc_trainer run ARGS --resume` into OUT, skipped while OUT/.done-stageN holds STAMP (its first
# line: the seconds the run took). A checkpoint resumes only the run that wrote it: the stamp of a
# run in progress is kept beside it, so an interrupted run resumes and a stale one restarts. LOG
# (optional, "" for none): the trainer's output is also written there.
train_stage() {  # out stage stamp log args...
  local out=$1 stage=$2 stamp=$3 log=$4
  shift 4
  if [ -f "$out/.done-stage$stage" ] && [ "$(sed -n 2p "$out/.done-stage$stage")" = "$stamp" ]; then
    echo "  $(basename "$out") stage $stage cached"
    return
  fi
  if restore_stage "$out" "$stage" "$stamp"; then
    echo "  $(basename "$out") stage $stage restored from the shipped $WEIGHTS_DIR/$(weights_key "$stage" "$stamp")"
    return
  fi
  local started=$out/.started-stage$stage
  if [ ! -f "$started" ] || [ "$(cat "$started")" != "$stamp" ]; then
    rm -rf "$out/checkpoints"
    mkdir -p "$out"
    printf '%s\n' "$stamp" > "$started"
  fi
  rm -f "$out/.done-stage$stage"
  local t0
  t0=$(date +%s)
  if [ -n "$log" ]; then
    "$B/trainer/reloc_trainer" run "$@" --resume 2>&1 | tee "$log"
  else
    "$B/trainer/reloc_trainer" run "$@" --resume
  fi
  printf '%s\n%s\n' $(( $(date +%s) - t0 )) "$stamp" > "$out/.done-stage$stage"
  rm -f "$started"
}

# Shipped stage outputs: bench/weights/<key>/ (committed) holds what a finished stage wrote (its
# bundle, job.json, its training log, its .done-stageN stamp) and their SHA256SUMS. A fresh machine
# restores a stage whose stamp is shipped instead of retraining it: the full bench's stages take
# hours on 2 cores, and a session's out/ does not outlive its machine. key: "stage N STAMP" hashed.
WEIGHTS_DIR=${RELOC_BENCH_WEIGHTS:-bench/weights}
weights_key() { printf 'stage %s %s' "$1" "$2" | sha256sum | cut -c1-16; }
stage_files() {  # out stage: the files the stage wrote (the scene is "scene" in every bench driver)
  local bundle=scene.safetensors f
  [ "$2" = 1 ] && bundle=scene.stage1.safetensors
  for f in "$1/$bundle" "$1/job.json" "$1/stage$2_log.csv"; do [ -f "$f" ] && echo "$f"; done
  return 0
}
restore_stage() {  # out stage stamp   (0: restored)
  local d; d=$WEIGHTS_DIR/$(weights_key "$2" "$3")
  [ -f "$d/.done-stage$2" ] && [ "$(sed -n 2p "$d/.done-stage$2")" = "$3" ] || return 1
  (cd "$d" && sha256sum --quiet -c SHA256SUMS) || { echo "bench: $d does not match its SHA256SUMS: retraining" >&2; return 1; }
  mkdir -p "$1"
  find "$d" -maxdepth 1 -type f ! -name SHA256SUMS -exec cp -p {} "$1/" \;
}
ship_stage() {  # out stage   (a finished stage into WEIGHTS_DIR)
  local done=$1/.done-stage$2 d
  [ -f "$done" ] || { echo "bench: $1 has no finished stage $2" >&2; return 1; }
  d=$WEIGHTS_DIR/$(weights_key "$2" "$(sed -n 2p "$done")")
  rm -rf "$d" && mkdir -p "$d"
  # shellcheck disable=SC2046
  cp -p $(stage_files "$1" "$2") "$done" "$d/"
  (cd "$d" && sha256sum -- * > SHA256SUMS)
  echo "  $1 stage $2 -> $d ($(du -sh "$d" | cut -f1))"
}

# Waits until a server's log says it is ready. Fails, printing the log, after SECONDS or as soon as
# PID (optional: the server's) has exited.
wait_ready() {  # log seconds [pid]
  local log=$1 end=$((SECONDS + $2)) pid=${3:-}
  until grep -q " ready" "$log" 2>/dev/null; do
    if [ "$SECONDS" -ge "$end" ] || { [ -n "$pid" ] && ! kill -0 "$pid" 2>/dev/null; }; then
      cat "$log" >&2
      return 1
    fi
    sleep 0.1
  done
}
