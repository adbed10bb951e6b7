#!/usr/bin/env bash
# The body of `make test-slurm` (run.sh bounds it with `timeout -k` and stops the daemons).
# Usage: inner.sh ROOT DIR. Daemons: munged, slurmctld, slurmd, started by hand (no systemd),
# listening on 127.0.0.1 only, their PIDs written to DIR/pids/ for run.sh.
set -euo pipefail
ROOT=$1
DIR=$2
VENV=${VENV:-$ROOT/.venv}
SNAKEMAKE=$VENV/bin/snakemake
PY=$VENV/bin/python
TINY=(--configfile config/config.yaml config/tiny.yaml)
log() { echo "test-slurm [$(date +%T)]: $*"; }

# 1. the Debian packages (the only step that installs anything; `make test` never does)
missing=()
for p in munge slurmctld slurmd slurm-client; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    log "installing ${missing[*]}"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        "${missing[@]}" >/dev/null
fi

# 2. munged with its own key, socket and files under DIR. Each daemon runs in its own session
# (so `timeout` stopping this script leaves them to run.sh, which first cancels the test's
# jobs) with DIR as its working directory (so run.sh finds their job steps).
cd "$DIR"
mungekey --create --keyfile="$DIR/munge.key" --force >/dev/null 2>&1 \
    || dd if=/dev/urandom of="$DIR/munge.key" bs=1024 count=1 status=none
chmod 400 "$DIR/munge.key"
setsid /usr/sbin/munged --foreground --force --key-file="$DIR/munge.key" \
    --socket="$DIR/munge.socket" --pid-file="$DIR/munged.pidfile" \
    --log-file="$DIR/munged.log" --seed-file="$DIR/munge.seed" &
echo $! > "$DIR/pids/munged"
for _ in $(seq 100); do [ -S "$DIR/munge.socket" ] && break; sleep 0.1; done
[ -S "$DIR/munge.socket" ] || { log "munged did not start"; cat "$DIR/munged.log"; exit 1; }

# 3. slurm.conf: this machine's CPUs and 80 % of its memory, free ports, 127.0.0.1 only
free_port() { "$PY" -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
CPUS=$(nproc)
MEM=$(awk '/MemTotal/ {print int($2 / 1024 * 0.8)}' /proc/meminfo)
mkdir -p "$DIR/state" "$DIR/spool"
sed -e "s|@DIR@|$DIR|g" -e "s|@CPUS@|$CPUS|" -e "s|@MEM@|$MEM|" \
    -e "s|@CTLDPORT@|$(free_port)|" -e "s|@DPORT@|$(free_port)|" \
    "$ROOT/tests/slurm/slurm.conf.in" > "$DIR/slurm.conf"
# The plugin's job steps drop SLURM_* variables before their nested srun, so the config must
# also be at the compiled-in default path; never over a real one.
SYS_CONF=/etc/slurm/slurm.conf
if [ -e "$SYS_CONF" ] && ! grep -q "^# g2p-slurm test config" "$SYS_CONF"; then
    log "refusing to run: $SYS_CONF exists (a real SLURM on this machine?)"; exit 1
fi
mkdir -p /etc/slurm
echo "$SYS_CONF" > "$DIR/installed_conf"
cp "$DIR/slurm.conf" "$SYS_CONF"
export SLURM_CONF=$SYS_CONF
setsid /usr/sbin/slurmctld -D -c -f "$SLURM_CONF" &
echo $! > "$DIR/pids/slurmctld"
setsid /usr/sbin/slurmd -D -N localhost -f "$SLURM_CONF" &
echo $! > "$DIR/pids/slurmd"
for _ in $(seq 120); do
    state=$(sinfo -h -n localhost -o %T 2>/dev/null || true)
    [ "$state" = idle ] && break
    sleep 0.5
done
if [ "$state" != idle ]; then
    log "node not idle (state '$state')"; tail -20 "$DIR/slurmctld.log" "$DIR/slurmd.log"; exit 1
fi
log "SLURM up: $(sinfo -h -o '%P %D %c %m %T')"
# the daemons listen on 127.0.0.1 only
if command -v ss >/dev/null; then
    wide=$(ss -ltnpH | grep -E "slurmctld|slurmd" | grep -v "127.0.0.1:" || true)
    [ -z "$wide" ] || { log "a daemon listens beyond 127.0.0.1: $wide"; exit 1; }
fi

# 4. the tiny preset through the SLURM profile (the test-only options: no accounting here),
# and beside it the same preset locally (step 6 compares their tables; the SLURM run mostly
# waits for status polls, so the two overlap)
local_dir=$DIR/local_run
mkdir -p "$local_dir"
cp -r "$ROOT/Snakefile" "$ROOT/workflow" "$ROOT/config" "$ROOT/profiles" "$local_dir/"
LOCAL_CMD='cd "$1" && t=$(date +%s) && "$2" --cores "$3" "${@:5}" > "$4/snakemake_local.log" 2>&1 \
    && echo $(( $(date +%s) - t )) > "$4/local_seconds"'
setsid bash -c "$LOCAL_CMD" local "$local_dir" "$SNAKEMAKE" "$CPUS" "$DIR" "${TINY[@]}" &
local_pid=$!
# its own process group, stopped with this script whatever happens
trap 'kill -KILL -- "-$local_pid" 2>/dev/null || true' EXIT
work=$DIR/slurm_run
mkdir -p "$work"
cp -r "$ROOT/Snakefile" "$ROOT/workflow" "$ROOT/config" "$ROOT/profiles" "$work/"
t0=$(date +%s)
(cd "$work" && "$SNAKEMAKE" --profile profiles/slurm "${TINY[@]}" --slurm-no-account \
    --slurm-status-command squeue --slurm-init-seconds-before-status-checks 5 \
    > "$DIR/snakemake_slurm.log" 2>&1) || {
    log "snakemake through SLURM failed"; tail -40 "$DIR/snakemake_slurm.log"; exit 1; }
log "SLURM run: $(( $(date +%s) - t0 )) s"

# 5. from the scheduler's side: every submission Snakemake reported is a SLURM job that ran
# on this node and completed
mapfile -t ids < <(grep -oE "SLURM jobid [0-9]+|external jobid '?[0-9]+" \
    "$DIR/snakemake_slurm.log" | grep -oE "[0-9]+$" | sort -un)
[ ${#ids[@]} -gt 0 ] || { log "no SLURM job ids in Snakemake's log"; exit 1; }
ctld_log=$DIR/slurmctld.log
for id in "${ids[@]}"; do
    if info=$(scontrol show job "$id" 2>/dev/null); then
        grep -q "JobState=COMPLETED" <<<"$info" || { log "job $id: $info"; exit 1; }
        grep -q "BatchHost=localhost" <<<"$info" || { log "job $id not on localhost: $info"; exit 1; }
        # one core a submission (profiles/slurm: its jobs run one after another)
        grep -q "NumCPUs=1 " <<<"$info" || { log "job $id asked for more than one core: $info"; exit 1; }
    else  # forgotten by slurmctld MinJobAge (300 s) after it ended: its log still has it
        grep -q "sched: Allocate JobId=$id NodeList=localhost #CPUs=1 " "$ctld_log" \
            && grep -q "_job_complete: JobId=$id WEXITSTATUS 0" "$ctld_log" \
            || { log "job $id: no one-core allocation on localhost or no clean exit in $ctld_log"
                 exit 1; }
    fi
done
log "${#ids[@]} SLURM jobs, all COMPLETED on localhost: ${ids[*]}"
echo "${#ids[@]}" > "$DIR/n_submissions"

# 6. the same preset locally (started in step 4); the tables must be equal
wait "$local_pid" || { log "local run failed"; tail -40 "$DIR/snakemake_local.log"; exit 1; }
log "local run: $(cat "$DIR/local_seconds") s (beside the SLURM run)"
"$PY" - "$work" "$local_dir" <<'PYEOF'
import sys
from pathlib import Path

import polars as pl

a, b = (Path(p) / "results" / "tiny" / "tables" for p in sys.argv[1:3])
for t in ("forward", "backward", "anova"):
    x, y = pl.read_parquet(a / f"{t}.parquet"), pl.read_parquet(b / f"{t}.parquet")
    assert x.schema == y.schema, (t, x.schema, y.schema)
    x, y = x.sort(x.columns), y.sort(y.columns)
    assert x.shape == y.shape and x.equals(y), f"{t}: SLURM and local tables differ"
    print(f"test-slurm: {t} table equal ({x.height} rows)")
PYEOF
log "passed"
