#!/bin/sh
# Start a single-node SLURM (controller, node daemon, munge) on this machine, as root, for
# tests/slurm.rs; prints the process ids it started, one "name pid" per line, so that the
# test stops exactly those. Debian packages: slurm-wlm, munge (.ci/run installs them).
# After ../shared/slurm-single-node.md.
set -e
host=$(hostname -s)
mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm /run/munge /var/log/munge /var/lib/munge
[ -f /etc/munge/munge.key ] || dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key 2>/dev/null
chown -R munge:munge /etc/munge /run/munge /var/log/munge /var/lib/munge
chmod 400 /etc/munge/munge.key
cat > /etc/slurm/slurm.conf <<CONF
ClusterName=thinsheet-test
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
NodeName=$host CPUs=$(nproc) State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
# Each daemon forks into the background and writes its pid file; the pid printed is the
# daemon's (from that file), not the short-lived parent's.
pid_of() { # pid_of FILE: the pid in FILE once the daemon has written it
  for _ in $(seq 50); do
    [ -s "$1" ] && { cat "$1"; return; }
    sleep 0.1
  done
  echo "no pid file $1" >&2; exit 1
}
if ! pgrep -x munged >/dev/null; then
  rm -f /run/munge/munged.pid
  su -s /bin/sh munge -c /usr/sbin/munged
  echo "munged $(pid_of /run/munge/munged.pid)"
fi
if ! pgrep -x slurmctld >/dev/null; then
  rm -f /run/slurmctld.pid
  /usr/sbin/slurmctld
  echo "slurmctld $(pid_of /run/slurmctld.pid)"
fi
if ! pgrep -x slurmd >/dev/null; then
  rm -f /run/slurmd.pid
  /usr/sbin/slurmd
  echo "slurmd $(pid_of /run/slurmd.pid)"
fi
# Wait (up to 30 s) for the node to take jobs.
for _ in $(seq 60); do
  if sinfo -h -o %T 2>/dev/null | grep -q -E '^(idle|mixed|allocated)'; then exit 0; fi
  sleep 0.5
done
echo "SLURM did not come up: sinfo says $(sinfo -h -o %T 2>&1)" >&2
exit 1
