#!/bin/bash
# nginx (open source) resolves upstream names once, at start. Run it, and reload it
# gracefully whenever the addresses of the upstream names change; SIGQUIT/SIGTERM go to it.
set -euo pipefail
names=$(sed -n 's/^ *server \([^: ]*\):[0-9]*.*/\1/p' /etc/nginx/nginx.conf | sort -u)
addresses() { for n in $names; do getent hosts "$n" | awk '{print $1}' || true; done; }
until [ -n "$(addresses)" ]; do sleep 0.5; done
nginx -g 'daemon off;' &
pid=$!
trap 'kill -QUIT $pid 2>/dev/null; wait $pid; exit 0' QUIT TERM INT
last=$(addresses)
while kill -0 "$pid" 2>/dev/null; do
  sleep 3 & wait $! || true
  now=$(addresses)
  if [ "$now" != "$last" ]; then last=$now; nginx -s reload || true; fi
done
wait "$pid"
