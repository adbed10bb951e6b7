#!/usr/bin/env bash
# make test-slurm: the tiny preset through profiles/slurm on a real, single-node SLURM that
# this script brings up (tests/slurm/inner.sh), checked from the scheduler's side and
# against a local run. Everything that can hang runs under `timeout -k`; whatever happens
# (failure, timeout, Ctrl-C), every daemon it started is then stopped here by its PID.
set -uo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
LIMIT=${SLURM_TEST_TIMEOUT:-1200}
DIR=$(mktemp -d /tmp/g2p-slurm.XXXXXX)
mkdir -p "$DIR/pids"

kill_tree() {
    local child
    for child in $(pgrep -P "$1" 2>/dev/null); do kill_tree "$child"; done
    kill -KILL "$1" 2>/dev/null
}

stop_daemons() {
    # first the test's jobs (their slurmstepd processes outlive slurmd), while slurmctld is up
    if [ -s "$DIR/pids/slurmctld" ] && kill -0 "$(cat "$DIR/pids/slurmctld")" 2>/dev/null; then
        export SLURM_CONF=$DIR/slurm.conf
        timeout -k 5 20 scancel --full --quiet --partition=test 2>/dev/null || true
        for _ in $(seq 60); do
            [ -z "$(timeout 5 squeue -h -t PD,R,CG -o %i 2>/dev/null)" ] && break
            sleep 0.5
        done
    fi
    for name in slurmd slurmctld munged; do
        f="$DIR/pids/$name"
        [ -s "$f" ] || continue
        pid=$(cat "$f")
        kill -TERM "$pid" 2>/dev/null || continue
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
        if kill -0 "$pid" 2>/dev/null; then
            echo "test-slurm: $name (pid $pid) ignored SIGTERM: SIGKILL" >&2
            kill -KILL "$pid" 2>/dev/null
        fi
    done
    # job steps that outlived it all (slurmstepd runs in DIR, where the daemons were started)
    for pid in $(pgrep -x slurmstepd 2>/dev/null); do
        case "$(readlink "/proc/$pid/cwd" 2>/dev/null)" in
            "$DIR"*) kill_tree "$pid" ;;
        esac
    done
    for name in slurmd slurmctld munged; do
        f="$DIR/pids/$name"
        if [ -s "$f" ] && kill -0 "$(cat "$f")" 2>/dev/null; then
            echo "test-slurm: $name (pid $(cat "$f")) still alive" >&2
        fi
    done
}
cleanup() {
    stop_daemons
    # the test's slurm.conf at the default path (inner.sh), only if it is still ours
    if [ -s "$DIR/installed_conf" ]; then
        conf=$(cat "$DIR/installed_conf")
        if grep -q "^# g2p-slurm test config" "$conf" 2>/dev/null; then rm -f "$conf"; fi
    fi
}
trap cleanup EXIT
trap 'exit 130' INT TERM

start=$(date +%s)
timeout -k 30 "$LIMIT" bash "$ROOT/tests/slurm/inner.sh" "$ROOT" "$DIR"
rc=$?
echo "test-slurm: exit $rc after $(( $(date +%s) - start )) s (logs in $DIR)"
if [ "$rc" = 124 ] || [ "$rc" = 137 ]; then
    echo "test-slurm: timed out after $LIMIT s" >&2
fi
exit "$rc"
