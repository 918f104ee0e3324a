#!/usr/bin/env bash
# Makes a PostgreSQL cluster dedicated to rmuq-server from the binaries of
# Debian's `postgresql` package, starts it, creates rmuq's role and database
# and prints the URL to give every rmuq-server (`--db`). See docs/deploy.md.
set -euo pipefail

prog=${0##*/}

usage() {
  cat <<EOF
Usage: $prog [OPTION]...

Makes a PostgreSQL cluster for rmuq-server with the newest PostgreSQL under
/usr/lib/postgresql/*/bin (Debian's postgresql package), starts it with
pg_ctl, creates a login role and a database owned by it, and prints the
postgres:// URL to pass to rmuq-server --db (the password shown as ***).

  --data-dir DIR        the cluster's data directory [/var/lib/rmuq/postgres]
  --port N              TCP port, also the socket's name [5433: Debian's own
                        cluster usually has 5432]
  --listen ADDRS        listen_addresses: comma-separated addresses, '*' for
                        all, '' for no TCP at all [localhost]
  --allow CIDR          also accept the role from this network over TCP (with
                        its password); repeat for more networks. Without it
                        only this machine can connect.
  --socket-dir DIR      directory of the Unix socket [/run/rmuq-postgres]
  --role NAME           login role rmuq-server connects as [rmuq]
  --database NAME       database rmuq-server keeps its tables in [rmuq]
  --password-env VAR    read the role's password from this environment
                        variable [RMUQ_DB_PASSWORD]
  --password-file FILE  read it from the first line of this file instead (it
                        must not be readable by group or others)
  --pg-bin DIR          PostgreSQL binaries to use [newest /usr/lib/postgresql/*/bin]
  --stop                stop the cluster again at the end (to hand it to the
                        systemd unit rmuq-postgres.service)
  --dry-run             print the commands it would run and run none of
                        them (it still reads the password and looks for
                        PostgreSQL, to check them)
  -h, --help            show this help

The password is never taken from the command line, where every user of the
machine could read it (ps). Run as root, the PostgreSQL programs run as the
user postgres (through runuser), as PostgreSQL refuses to run as root; run as
another user, they run as that user and the cluster is theirs.

The configuration (rmuq.conf and pg_hba.conf in the data directory) is
written only when the cluster is made. On an existing cluster the script
starts it if it is stopped and sets the role's password, the database and
its owner again; its settings stay as they are.
EOF
}

die() {
  printf '%s: %s\n' "$prog" "$*" >&2
  exit 1
}

data_dir=/var/lib/rmuq/postgres
port=5433
listen=localhost
socket_dir=/run/rmuq-postgres
role=rmuq
database=rmuq
password_env=RMUQ_DB_PASSWORD
password_file=
pg_bin=
stop_after=0
dry_run=0
allow=()

# Both `--opt VALUE` and `--opt=VALUE`, as the other rmuq tools accept.
while [ $# -gt 0 ]; do
  opt=$1
  value=
  has_value=0
  case $opt in
    --*=*)
      value=${opt#*=}
      opt=${opt%%=*}
      has_value=1
      ;;
  esac
  case $opt in
    --data-dir | --port | --listen | --allow | --socket-dir | --role | --database | --password-env | --password-file | --pg-bin)
      if [ "$has_value" = 0 ]; then
        [ $# -ge 2 ] || die "$opt needs a value (see --help)"
        value=$2
        shift
      fi
      ;;
    --stop | --dry-run | -h | --help)
      [ "$has_value" = 0 ] || die "$opt takes no value"
      ;;
    *) die "unknown option $opt (see --help)" ;;
  esac
  case $opt in
    --data-dir) data_dir=$value ;;
    --port) port=$value ;;
    --listen) listen=$value ;;
    --allow) allow+=("$value") ;;
    --socket-dir) socket_dir=$value ;;
    --role) role=$value ;;
    --database) database=$value ;;
    --password-env) password_env=$value ;;
    --password-file) password_file=$value ;;
    --pg-bin) pg_bin=$value ;;
    --stop) stop_after=1 ;;
    --dry-run) dry_run=1 ;;
    -h | --help)
      usage
      exit 0
      ;;
  esac
  shift
done

# Names go into SQL, a URL and pg_hba.conf unquoted: plain lower-case
# identifiers need no quoting or escaping in any of them.
name_re='^[a-z_][a-z0-9_]{0,62}$'
[[ $role =~ $name_re ]] || die "--role must be a lower-case name of letters, digits and _ (got '$role')"
[[ $database =~ $name_re ]] || die "--database must be a lower-case name of letters, digits and _ (got '$database')"
[[ $port =~ ^[1-9][0-9]{0,4}$ && $port -ge 1 && $port -le 65535 ]] || die "--port must be 1 to 65535 (got '$port')"
[[ $listen =~ ^[A-Za-z0-9.:,*_-]*$ ]] || die "--listen must be addresses or host names, comma-separated (got '$listen')"
for net in ${allow[@]+"${allow[@]}"}; do
  [[ $net =~ ^[0-9A-Fa-f.:]+/[0-9]{1,3}$ ]] || die "--allow must be a network in CIDR form, like 10.1.0.0/16 (got '$net')"
done
# Both paths go into postgresql.conf between single quotes, and PostgreSQL
# resolves relative ones against the data directory, not against here.
for dir in "$data_dir" "$socket_dir"; do
  [[ $dir == /* ]] || die "directories must be absolute paths (got '$dir')"
  [[ $dir != *"'"* && $dir != *$'\n'* ]] || die "directories must not contain quotes or newlines (got '$dir')"
done
# The kernel limits a socket's path to 107 bytes.
[ $((${#socket_dir} + 16)) -le 107 ] || die "--socket-dir is too long for a Unix socket path (at most 91 characters)"

# The newest major version, if several are installed side by side (as
# Debian allows during an upgrade).
if [ -z "$pg_bin" ]; then
  pg_bin=$(
    for initdb in /usr/lib/postgresql/*/bin/initdb; do
      [ -x "$initdb" ] && printf '%s\n' "${initdb%/initdb}"
    done | sort -t / -k 5,5n | tail -n 1
  )
  [ -n "$pg_bin" ] || die "PostgreSQL's server programs are not installed (no /usr/lib/postgresql/*/bin/initdb): apt-get install postgresql"
fi
for program in initdb pg_ctl psql; do
  [ -x "$pg_bin/$program" ] || die "$pg_bin/$program is missing: apt-get install postgresql, or give --pg-bin"
done
pg_version=$("$pg_bin/pg_ctl" --version | sed -n 's/^[^0-9]*\([0-9][0-9]*\).*/\1/p')

as_root=0
if [ "$(id -u)" = 0 ]; then
  as_root=1
  id postgres >/dev/null 2>&1 || die "running as root needs the user postgres (made by Debian's postgresql package): apt-get install postgresql"
  command -v runuser >/dev/null || die "running as root needs runuser (util-linux) to run PostgreSQL as postgres"
  superuser=postgres
else
  superuser=$(id -un)
fi

if [ -n "$password_file" ]; then
  [[ -f $password_file && -r $password_file ]] || die "cannot read the password file $password_file"
  # A password other users can read is no secret.
  mode=$(stat -c %a -- "$password_file")
  [ $((8#$mode & 8#077)) = 0 ] || die "$password_file is readable by others (mode $mode): chmod 600 $password_file"
  IFS= read -r password <"$password_file" || [ -n "${password-}" ] || die "$password_file is empty"
else
  [[ $password_env =~ ^[A-Za-z_][A-Za-z0-9_]*$ ]] || die "--password-env must name an environment variable (got '$password_env')"
  password=${!password_env-}
  [ -n "$password" ] || die "no password: set $password_env (or give --password-file FILE); it is never read from the command line"
fi
[ -n "$password" ] || die "the password is empty"
[[ $password != *[[:cntrl:]]* ]] || die "the password must not contain control characters"

# Prints a command the way a shell would read it back.
show() {
  local out
  printf -v out '%q ' "$@"
  if [ "$dry_run" = 1 ]; then
    printf '%s\n' "${out% }"
  else
    printf '+ %s\n' "${out% }" >&2
  fi
}

run() {
  show "$@"
  [ "$dry_run" = 1 ] || "$@"
}

# PostgreSQL's programs, as postgres when this script is root.
as_pg=()
[ "$as_root" = 0 ] || as_pg=(runuser -u postgres --)
pg() {
  run "${as_pg[@]}" "$@"
}

# Writes stdin to a file of the cluster, owned by the cluster's user.
pg_write() {
  local file=$1 content
  content=$(cat)
  if [ "$dry_run" = 1 ]; then
    printf 'cat > %q <<EOF\n%s\nEOF\n' "$file" "$content"
    return
  fi
  printf '+ write %s\n' "$file" >&2
  printf '%s\n' "$content" | "${as_pg[@]}" tee "$file" >/dev/null
}

# Creates a directory for the cluster's user, mode `mode`; an existing one is
# checked, never changed, since it may be shared (/tmp, /run/postgresql).
make_dir() {
  local dir=$1 mode=$2
  if [ -d "$dir" ]; then
    return
  fi
  if [ "$as_root" = 0 ] && [ ! -w "$(dirname -- "$dir")" ]; then
    die "cannot create $dir as $(id -un): give a directory of your own (--socket-dir, --data-dir)"
  fi
  run mkdir -p -- "$dir"
  [ "$as_root" = 0 ] || run chown postgres:postgres -- "$dir"
  run chmod "$mode" -- "$dir"
}

# As root, a directory root can use may still be out of postgres's reach
# (a parent of mode 0700 or 0750): initdb would then fail with a bare
# "permission denied".
check_reach() {
  local dir=$1
  [ "$as_root" = 1 ] || return 0
  show "${as_pg[@]}" test -w "$dir" -a -x "$dir"
  [ "$dry_run" = 1 ] && return 0
  "${as_pg[@]}" test -w "$dir" -a -x "$dir" ||
    die "the user postgres cannot write $dir: a parent directory is not open to it (see: namei -l $dir)"
}

fresh=1
if [ -f "$data_dir/PG_VERSION" ]; then
  fresh=0
  existing=$(cat "$data_dir/PG_VERSION")
  [ "$existing" = "$pg_version" ] ||
    die "$data_dir holds a PostgreSQL $existing cluster but $pg_bin is PostgreSQL $pg_version (give --pg-bin /usr/lib/postgresql/$existing/bin)"
  printf '%s: %s already holds a cluster: its configuration stays as it is\n' "$prog" "$data_dir" >&2
elif [ -d "$data_dir" ] && [ -n "$(ls -A -- "$data_dir")" ]; then
  die "$data_dir is not empty and holds no PostgreSQL cluster: choose an empty or new --data-dir"
fi

if [ "$fresh" = 1 ]; then
  # initdb refuses a data directory that others can read.
  if [ -d "$data_dir" ]; then
    [ "$as_root" = 0 ] || run chown postgres:postgres -- "$data_dir"
    run chmod 700 -- "$data_dir"
  else
    make_dir "$data_dir" 700
  fi
fi
# Open to all: who may connect is pg_hba.conf's decision (peer on the socket).
make_dir "$socket_dir" 755
check_reach "$data_dir"
check_reach "$socket_dir"

if [ "$fresh" = 1 ]; then
  # --auth-local=peer: on the socket the kernel names the connecting OS
  # user, so the superuser (this script's user, or postgres) and a role
  # whose name is an OS user log in with no password to leak or store;
  # no other OS user gets in, whatever it claims. (trust would let every
  # local user be any role.)
  # --auth-host=scram-sha-256: over TCP a role needs its password, checked
  # by a challenge that never sends it (md5 is weaker, password sends it).
  # --data-checksums: storage corruption is reported instead of read back
  # as data, for a few percent of CPU.
  # --no-locale: rmuq sorts nothing by human language; the C locale keeps
  # the cluster independent of the locales installed on the machine.
  pg "$pg_bin/initdb" -D "$data_dir" --auth-local=peer --auth-host=scram-sha-256 \
    --encoding=UTF8 --no-locale --data-checksums

  # Settings in a file of their own, included once, so that the stock
  # postgresql.conf stays as initdb wrote it, for comparison and upgrades.
  pg_write "$data_dir/rmuq.conf" <<EOF
# Written by $prog when it made this cluster for rmuq-server.
listen_addresses = '$listen'
port = $port
unix_socket_directories = '$socket_dir'
password_encryption = 'scram-sha-256'
EOF
  if [ "$dry_run" = 1 ]; then
    printf "echo \"include = 'rmuq.conf'\" >> %q\n" "$data_dir/postgresql.conf"
  else
    printf '+ append include to %s\n' "$data_dir/postgresql.conf" >&2
    # Appending keeps the file's owner, postgres, even when root appends.
    printf "\n# rmuq-server's settings.\ninclude = 'rmuq.conf'\n" >>"$data_dir/postgresql.conf"
  fi

  # The whole access policy of this dedicated cluster, first match wins.
  {
    printf '# Written by %s. TYPE DATABASE USER ADDRESS METHOD; first match wins.\n' "$prog"
    printf 'local   all          all                 peer\n'
    printf 'local   replication  all                 peer\n'
    printf 'host    all          all   127.0.0.1/32  scram-sha-256\n'
    printf 'host    all          all   ::1/128       scram-sha-256\n'
    for net in ${allow[@]+"${allow[@]}"}; do
      printf 'host    %s  %s  %s  scram-sha-256\n' "$database" "$role" "$net"
    done
  } | pg_write "$data_dir/pg_hba.conf"
fi

# pg_ctl status: 0 running, 3 stopped, 4 no cluster yet (a dry run's).
running=0
if [ "$dry_run" = 0 ] && [ "$fresh" = 0 ]; then
  if "${as_pg[@]}" "$pg_bin/pg_ctl" -D "$data_dir" status >/dev/null 2>&1; then
    running=1
  fi
fi
log=$data_dir/startup.log
if [ "$running" = 1 ]; then
  printf '%s: the cluster in %s is already running\n' "$prog" "$data_dir" >&2
else
  # -w: return once it accepts connections, so the role can be made next.
  # The log stays in the data directory, where only postgres reads it.
  if ! pg "$pg_bin/pg_ctl" -D "$data_dir" -l "$log" -w -t 60 start; then
    tail -n 20 -- "$log" >&2 || true
    die "PostgreSQL did not start (its log: $log)"
  fi
fi

# What the running server really uses: an existing cluster keeps the port
# and socket directory it was made with, whatever the options say now.
if [ "$dry_run" = 0 ]; then
  mapfile -t pid_lines <"$data_dir/postmaster.pid"
  port=${pid_lines[3]}
  socket_dir=${pid_lines[4]:-$socket_dir}
  listen=${pid_lines[5]-}
fi

# The password travels on psql's standard input, never its command line.
# SQL strings: with standard_conforming_strings (the default since 9.1) a
# quote is doubled and nothing else is special.
sql_password=${password//\'/\'\'}
sql() {
  local pw=$1
  cat <<EOF
\\set ON_ERROR_STOP on
-- A failed statement would otherwise be logged with the password in it.
SET log_statement = 'none';
SET log_min_error_statement = 'panic';
SET password_encryption = 'scram-sha-256';
SELECT NOT EXISTS (SELECT 1 FROM pg_roles WHERE rolname = '$role') AS new_role \\gset
\\if :new_role
CREATE ROLE $role LOGIN PASSWORD '$pw';
\\else
ALTER ROLE $role LOGIN PASSWORD '$pw';
\\endif
SELECT NOT EXISTS (SELECT 1 FROM pg_database WHERE datname = '$database') AS new_database \\gset
\\if :new_database
CREATE DATABASE $database OWNER $role;
\\else
ALTER DATABASE $database OWNER TO $role;
\\endif
-- Only its owner (and superusers) may connect to rmuq's database.
REVOKE CONNECT, TEMPORARY ON DATABASE $database FROM PUBLIC;
EOF
}
psql_args=(-X -q -h "$socket_dir" -p "$port" -U "$superuser" -d postgres)
if [ "$dry_run" = 1 ]; then
  show "${as_pg[@]}" "$pg_bin/psql" "${psql_args[@]}"
  printf '  with this on its standard input:\n'
  sql '***' | sed 's/^/    /'
else
  printf '+ %s< (SQL that creates role %s and database %s)\n' "$(printf '%q ' "${as_pg[@]}" "$pg_bin/psql" "${psql_args[@]}")" "$role" "$database" >&2
  sql "$sql_password" | "${as_pg[@]}" "$pg_bin/psql" "${psql_args[@]}"
fi

if [ "$stop_after" = 1 ]; then
  pg "$pg_bin/pg_ctl" -D "$data_dir" -m fast -w stop
fi

# The host clients on other machines use: the listen address itself, unless
# it stands for every address.
first=${listen%%,*}
case $first in
  '*' | 0.0.0.0 | '::') host=${HOSTNAME:-localhost} ;;
  *:*) host="[$first]" ;;
  *) host=$first ;;
esac
state=running
[ "$stop_after" = 0 ] || state=stopped
[ "$dry_run" = 0 ] || state="would be running"
printf '\nPostgreSQL %s cluster for rmuq in %s (%s).\n' "$pg_version" "$data_dir" "$state"
if [ -n "$listen" ]; then
  printf 'Give every rmuq-server this URL, with the password in place of ***:\n'
  printf '  --db postgres://%s:***@%s:%s/%s\n' "$role" "$host" "$port" "$database"
  if [[ $password == *[^A-Za-z0-9._~-]* ]]; then
    printf 'The password has characters a URL reserves: write each as %%XX (for example @ as %%40).\n'
  fi
  if [ ${#allow[@]} = 0 ] && [ "$host" != localhost ] && [[ $host != 127.* ]] && [ "$host" != '[::1]' ]; then
    printf 'Only this machine may connect so far: give --allow CIDR for the workers'"'"' networks when making the cluster.\n'
  fi
fi
printf 'On this machine the OS user %s connects over the socket with no password:\n' "$role"
printf '  --db postgres://%s@localhost:%s/%s?host=%s\n' "$role" "$port" "$database" "$socket_dir"
