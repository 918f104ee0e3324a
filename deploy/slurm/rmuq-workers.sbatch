#!/usr/bin/env bash
# rmuq-server workers as a Slurm job array: every task is one rmuq-server on
# the shared PostgreSQL database, taking studies from its queue until the
# job ends. Clients submit through a server with a TCP listener (or any
# server's socket); these workers only run work. See docs/deploy.md.
#
#   sbatch deploy/slurm/rmuq-workers.sbatch                   # 4 workers, 8 cores each
#   sbatch --array=0-15 --cpus-per-task=32 deploy/slurm/rmuq-workers.sbatch
#   sbatch deploy/slurm/rmuq-workers.sbatch --max-running 2   # extra rmuq-server flags
#
# The database URL (postgres://USER:PASSWORD@HOST:PORT/DB) comes from the
# file $RMUQ_DB_FILE (default ~/.config/rmuq/db-url, mode 600), or from the
# environment variable RMUQ_DB. It is never written into this script or
# passed on sbatch's command line, which other users can read.
#
# RMUQ_SERVER_BIN names the rmuq-server program (default: the one on PATH),
# RMUQ_SHUTDOWN_GRACE its --shutdown-grace (default 30 s), and
# RMUQ_DRY_RUN=1 prints the command instead of running it.
#
#SBATCH --job-name=rmuq-workers
#SBATCH --array=0-3
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=8
# Memory grows with the samples of the running studies: measure yours.
#SBATCH --mem=8G
#SBATCH --time=12:00:00
# SIGTERM to this script (B:) 120 s before the time limit: the worker
# finishes the window it is computing, stores it and gives its study back to
# the queue, where another worker takes it over. Without this Slurm sends
# SIGTERM only at the limit and SIGKILL KillWait (often 30 s) later.
#SBATCH --signal=B:TERM@120
#SBATCH --output=rmuq-worker-%A_%a.out
set -euo pipefail

prog=rmuq-workers
die() {
  printf '%s: %s\n' "$prog" "$*" >&2
  exit 1
}

dry_run=${RMUQ_DRY_RUN:-0}
[[ $dry_run == 0 || $dry_run == 1 ]] || die "RMUQ_DRY_RUN must be 0 or 1 (got '$dry_run')"

# The URL: the environment wins, so one submission can point elsewhere.
url=${RMUQ_DB-}
if [ -z "$url" ]; then
  file=${RMUQ_DB_FILE:-${HOME-}/.config/rmuq/db-url}
  if [ ! -e "$file" ]; then
    die "no database URL: set RMUQ_DB, or write the URL into $file (chmod 600) or into a file named by RMUQ_DB_FILE"
  fi
  [[ -f $file && -r $file ]] || die "cannot read the database URL file $file"
  # Its password is the database's: refused unless only its owner, this
  # job's user, can read it.
  read -r owner mode < <(stat -c '%u %a' -- "$file")
  [ "$owner" = "$(id -u)" ] || die "$file belongs to uid $owner, not to $(id -un): it must be this user's own file"
  [ $((8#$mode & 8#077)) = 0 ] || die "$file is readable by others (mode $mode): chmod 600 $file"
  IFS= read -r url <"$file" || [ -n "$url" ] || die "$file is empty"
  [ -n "$url" ] || die "$file is empty (the URL goes on its first line)"
fi
[[ $url == postgres://* || $url == postgresql://* ]] ||
  die "the database URL must be postgres://USER:PASSWORD@HOST:PORT/DB: workers on several nodes share one PostgreSQL database (a SQLite file serves one server)"
[[ $url != *[[:space:][:cntrl:]]* ]] || die "the database URL must not contain spaces or control characters"

# A command line is readable by every user of the node (ps, /proc/PID/cmdline),
# a process's environment only by its own user. So the password leaves the
# URL and reaches rmuq-server as PGPASSWORD, which its PostgreSQL driver
# reads, as libpq does, when the URL has none.
scheme=${url%%://*}
rest=${url#*://}
authority=${rest%%[/?#]*}
path=${rest:${#authority}}
password=
if [[ $authority == *@* ]]; then
  # As in URL parsers, the last @ ends the user part and its first : starts the password.
  userinfo=${authority%@*}
  hostport=${authority##*@}
  if [[ $userinfo == *:* ]]; then
    user=${userinfo%%:*}
    encoded=${userinfo#*:}
    if [[ $encoded =~ %([^0-9A-Fa-f]|.[^0-9A-Fa-f]|.?$) ]]; then
      die "the URL's password has a % that does not start %XX (write % itself as %25)"
    fi
    # Percent-decoded as the driver would: backslashes doubled first so that
    # printf %b reads only the \xHH made from %HH.
    encoded=${encoded//\\/\\\\}
    printf -v password '%b' "${encoded//%/\\x}"
    authority=$user@$hostport
  fi
fi
case $path in
  *'?password='* | *'&password='*)
    die "put the password in the URL's user part (postgres://USER:PASSWORD@HOST/DB), not in ?password=, so that it stays off the command line"
    ;;
esac
db_url=$scheme://$authority$path

# The job's cores (Slurm's cgroup confines the job to them); --threads 0
# would count the node's.
threads=${SLURM_CPUS_PER_TASK:-}
[[ $threads =~ ^[1-9][0-9]*$ ]] || die "SLURM_CPUS_PER_TASK is unset or not a number (got '$threads'): submit with --cpus-per-task"
grace=${RMUQ_SHUTDOWN_GRACE:-30}
[[ $grace =~ ^[0-9]+$ ]] || die "RMUQ_SHUTDOWN_GRACE must be whole seconds (got '$grace')"
# A stop waits up to the grace for the running studies, then up to the grace
# again for the socket's connections; both must fit in the 120 s of
# --signal=B:TERM@120.
[ $((2 * grace)) -lt 120 ] || die "RMUQ_SHUTDOWN_GRACE=$grace: twice it must stay under the 120 s the job gets before its time limit"

server=${RMUQ_SERVER_BIN:-rmuq-server}
if ! command -v -- "$server" >/dev/null 2>&1; then
  [ "$dry_run" = 1 ] || die "$server not found: put rmuq-server on PATH or name it in RMUQ_SERVER_BIN"
  printf '%s: warning: %s not found (put it on PATH or name it in RMUQ_SERVER_BIN)\n' "$prog" "$server" >&2
fi

# The socket goes in a fresh directory of mode 0700 under the job's
# temporary directory: nobody else on a shared node can connect, and
# nothing is left behind. Sites with job_container/tmpfs give each job a
# private /tmp; others often point TMPDIR at a per-job directory.
tmp=${TMPDIR:-/tmp}
tag=${SLURM_ARRAY_JOB_ID:-${SLURM_JOB_ID:-local}}_${SLURM_ARRAY_TASK_ID:-0}
if [ "$dry_run" = 1 ]; then
  dir=$tmp/rmuq-worker-$tag.XXXXXX
else
  dir=$(mktemp -d -- "$tmp/rmuq-worker-$tag.XXXXXX")
  trap 'rm -rf -- "$dir"' EXIT
fi
socket=$dir/rmuq.sock
# The kernel limits a socket's path to 107 bytes.
[ ${#socket} -le 107 ] || die "the socket path $socket is too long: point TMPDIR at a shorter directory"

args=(
  --db "$db_url"
  --threads "$threads"
  --socket "$socket"
  --socket-mode 600
  --shutdown-grace "$grace"
  "$@"
)

redacted=$db_url
[ -z "$password" ] || redacted=${db_url/"$authority"/${authority/@/:***@}}
printf '%s: task %s on %s, %s threads, database %s\n' "$prog" "$tag" "${SLURMD_NODENAME:-$(uname -n)}" "$threads" "$redacted" >&2

if [ "$dry_run" = 1 ]; then
  shown=$(printf '%q ' "$server" "${args[@]}")
  [ -z "$password" ] || shown="PGPASSWORD=*** $shown"
  printf '%s\n' "${shown% }"
  exit 0
fi

if [ -n "$password" ]; then
  PGPASSWORD=$password "$server" "${args[@]}" </dev/null &
else
  "$server" "${args[@]}" </dev/null &
fi
server_pid=$!
unset password

# Slurm's SIGTERM (B:, the time limit, scancel) reaches this shell; the
# server stops cleanly on SIGTERM. A trapped signal interrupts `wait`, so
# wait again until the server itself has exited, and exit with its status.
trap 'kill -TERM "$server_pid" 2>/dev/null || true' TERM INT HUP
status=0
wait "$server_pid" || status=$?
while kill -0 "$server_pid" 2>/dev/null; do
  status=0
  wait "$server_pid" || status=$?
done
printf '%s: rmuq-server exited with status %s\n' "$prog" "$status" >&2
exit "$status"
