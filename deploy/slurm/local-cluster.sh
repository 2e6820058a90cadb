#!/usr/bin/env bash
# A real single-node Slurm cluster on this machine, for testing the job scripts (as root):
#
#   deploy/slurm/local-cluster.sh start DIR   # prints `export SLURM_CONF=DIR/slurm.conf`
#   deploy/slurm/local-cluster.sh stop DIR
#
# Installs Slurm and MUNGE from Debian's packages if they are missing. Everything else
# (configuration, MUNGE key and socket, state, logs, pid files) lives in DIR, so nothing
# of the machine's own configuration is touched; clients find the cluster through
# SLURM_CONF. The daemons are stopped by the pids they wrote, never by name.
set -euo pipefail
usage="usage: local-cluster.sh start|stop DIR"
action=${1:?$usage}
dir=${2:?$usage}
ctld_port=${FEEDLAB_SLURMCTLD_PORT:-17817}
d_port=${FEEDLAB_SLURMD_PORT:-17818}

install_if_missing() {
    if [[ -x /usr/sbin/slurmctld && -x /usr/sbin/slurmd && -x /usr/sbin/munged ]]; then
        return
    fi
    [[ $(id -u) == 0 ]] || { echo "local-cluster.sh: installing Slurm needs root" >&2; exit 1; }
    echo "installing slurm-wlm and munge from Debian's packages" >&2
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends slurm-wlm munge >&2
}

stop_pid_file() {
    local file=$1
    [[ -f "$file" ]] || return 0
    local pid
    pid=$(cat "$file")
    if [[ -n "$pid" ]] && kill -0 "$pid" 2>/dev/null; then
        kill "$pid"
        for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -0 "$pid" 2>/dev/null && kill -9 "$pid"
    fi
    rm -f "$file"
}

stop() {
    stop_pid_file "$dir/slurmd.pid"
    stop_pid_file "$dir/slurmctld.pid"
    stop_pid_file "$dir/munge/munged.pid"
}

start() {
    install_if_missing
    # A cluster left running (its test killed before it could stop it) holds the ports:
    # say so instead of failing obscurely.
    local busy
    busy=$(ss -Hltnp "( sport = :$ctld_port or sport = :$d_port )" 2>/dev/null || true)
    if [[ -n "$busy" ]]; then
        echo "local-cluster.sh: ports $ctld_port/$d_port are in use (a cluster left running? stop it by its pid):" >&2
        echo "$busy" >&2
        exit 1
    fi
    mkdir -p "$dir"/{state,spool,log,munge,munge-socket}
    dir=$(cd "$dir" && pwd)
    # MUNGE runs as its own user and insists on private, non-writable-by-others paths.
    chmod 755 "$dir"
    local parent=$dir
    while [[ "$parent" != / ]]; do parent=$(dirname "$parent"); chmod o+x "$parent" 2>/dev/null || true; done
    [[ -f "$dir/munge/munge.key" ]] || head -c 1024 /dev/urandom > "$dir/munge/munge.key"
    chown -R munge:munge "$dir/munge" "$dir/munge-socket"
    chmod 700 "$dir/munge"; chmod 400 "$dir/munge/munge.key"; chmod 755 "$dir/munge-socket"
    runuser -u munge -- /usr/sbin/munged --key-file="$dir/munge/munge.key" --socket="$dir/munge-socket/socket" \
        --pid-file="$dir/munge/munged.pid" --log-file="$dir/munge/munged.log" --seed-file="$dir/munge/seed"
    local host
    host=$(hostname -s)
    cat > "$dir/slurm.conf" <<CONF
ClusterName=feedlab
SlurmctldHost=$host
SlurmctldPort=$ctld_port
SlurmdPort=$d_port
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge-socket/socket
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
ReturnToService=2
MinJobAge=3600
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
NodeName=$host CPUs=$(nproc) RealMemory=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 2048 )) State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
    export SLURM_CONF="$dir/slurm.conf"
    /usr/sbin/slurmctld -i -f "$SLURM_CONF"
    /usr/sbin/slurmd -f "$SLURM_CONF"
    for _ in $(seq 300); do
        if sinfo -h -o %t 2>/dev/null | grep -qx idle; then
            echo "export SLURM_CONF=$SLURM_CONF"
            return
        fi
        sleep 0.1
    done
    echo "local-cluster.sh: the node did not become idle in 30 s; see $dir/log/" >&2
    sinfo >&2 || true
    stop
    exit 1
}

case "$action" in
    start) start ;;
    stop) stop ;;
    *) echo "$usage" >&2; exit 2 ;;
esac
