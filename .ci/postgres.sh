#!/usr/bin/env bash
# Start a throwaway PostgreSQL server for the repository tests; prints the SQLAlchemy URL.
#   url=$(bash .ci/postgres.sh start DIR)   ...   bash .ci/postgres.sh stop DIR
# Installs PostgreSQL from the Debian packages if it is absent. Runs the server as the
# 'postgres' system user (initdb refuses root), on a Unix socket inside DIR only (no TCP).
set -euo pipefail
cmd=$1; dir=$(readlink -f "$2")
bindir() {
    local d
    d=$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -1 || true)
    if [ -z "$d" ]; then
        if command -v apt-get >/dev/null; then
            (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq postgresql >/dev/null) >&2
        fi
        d=$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -1 || true)
    fi
    [ -n "$d" ] || { echo "postgres.sh: PostgreSQL is not available" >&2; exit 1; }
    echo "$d"
}
as_pg() { if [ "$(id -u)" = 0 ]; then runuser -u postgres -- "$@"; else "$@"; fi; }
case "$cmd" in
start)
    bin=$(bindir)
    mkdir -p "$dir"
    if [ "$(id -u)" = 0 ]; then chown postgres "$dir"; chmod 700 "$dir"; fi
    as_pg "$bin/initdb" -D "$dir/data" -U postgres --auth=trust -E UTF8 >/dev/null
    as_pg "$bin/pg_ctl" -D "$dir/data" -l "$dir/server.log" -w \
        -o "-k $dir -c listen_addresses='' -c fsync=off -c max_connections=50" start >/dev/null
    as_pg "$bin/createdb" -h "$dir" -U postgres ltpda_test
    echo "postgresql+psycopg://postgres@/ltpda_test?host=$dir"
    ;;
stop)
    bin=$(bindir)
    [ -d "$dir/data" ] && as_pg "$bin/pg_ctl" -D "$dir/data" -m fast -w stop >/dev/null || true
    rm -rf "$dir"
    ;;
*) echo "usage: postgres.sh start|stop DIR" >&2; exit 2 ;;
esac
