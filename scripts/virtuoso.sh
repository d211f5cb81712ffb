#!/usr/bin/env bash
# A private Virtuoso 7.2 for trying wasn's fleet by hand (the tests start
# their own the same way, tests/common/mod.rs): its own database in DIR,
# free loopback ports, updates granted to the SPARQL endpoint's user.
#   bash scripts/virtuoso.sh start DIR   # prints the URL for --server / --store
#   bash scripts/virtuoso.sh stop DIR    # stops it and removes DIR
set -euo pipefail
cmd="${1:?start or stop}"; dir="${2:?a directory for the database}"
case "$cmd" in
  stop)
    if [ -f "$dir/pid" ]; then
      pid="$(cat "$dir/pid")"
      kill "$pid" 2>/dev/null || true
      for _ in $(seq 1 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    fi
    rm -rf "$dir"; exit 0 ;;
  start) ;;
  *) echo "usage: $0 start|stop DIR" >&2; exit 2 ;;
esac
command -v virtuoso-t >/dev/null || { echo "virtuoso-t is missing: bash scripts/setup-tests.sh installs virtuoso-opensource" >&2; exit 1; }
mkdir -p "$dir"; dir="$(cd "$dir" && pwd)"
port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
sql=$(port); http=$(port)
cat > "$dir/virtuoso.ini" <<INI
[Database]
DatabaseFile = $dir/virtuoso.db
ErrorLogFile = $dir/virtuoso.log
LockFile = $dir/virtuoso.lck
TransactionFile = $dir/virtuoso.trx
xa_persistent_file = $dir/virtuoso.pxa
FileExtend = 200
Striping = 0
TempStorage = TempDatabase
[TempDatabase]
DatabaseFile = $dir/virtuoso-temp.db
TransactionFile = $dir/virtuoso-temp.trx
[Parameters]
ServerPort = 127.0.0.1:$sql
DisableUnixSocket = 1
CheckpointInterval = 60
DirsAllowed = $dir
NumberOfBuffers = 10000
MaxDirtyBuffers = 6000
[HTTPServer]
ServerPort = 127.0.0.1:$http
ServerThreads = 10
MaxKeepAlives = 10
KeepAliveTimeout = 10
EnabledDavVSP = 0
[SPARQL]
ResultSetMaxRows = 100000
MaxQueryExecutionTime = 60
INI
(cd "$dir" && exec virtuoso-t +foreground +configfile "$dir/virtuoso.ini" >"$dir/out.log" 2>&1) &
echo $! >"$dir/pid"
for _ in $(seq 1 300); do
  if isql-vt "$sql" dba dba 'exec=GRANT SPARQL_UPDATE TO "SPARQL";' >/dev/null 2>&1; then
    echo "http://127.0.0.1:$http/sparql/"; exit 0
  fi
  sleep 0.2
done
echo "Virtuoso did not answer within 60 s (see $dir/virtuoso.log)" >&2; exit 1
