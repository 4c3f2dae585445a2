#!/usr/bin/env bash
# Generates what a TLS + token deployment needs, once, into DIR (default deploy/secrets/, which git
# ignores): a CA (ca.pem, ca.key), the learner's certificate signed by it (learner.pem,
# learner.key; valid for the names `learner`, `localhost` and the address 127.0.0.1, plus any
# names in $WINDFARM_TLS_NAMES, space-separated), and token.env (WINDFARM_TOKEN=<random>).
# Files already there are kept, so a rerun changes nothing. Nothing generated is ever committed.
#
# The files are world-readable because the containers run as uid 10001 and compose bind-mounts
# them as they are: fine on a workstation; on a cluster use Kubernetes Secrets (deploy/k8s/).
set -euo pipefail
dir="${1:-$(cd "$(dirname "$0")" && pwd)/secrets}"
mkdir -p "$dir"
cd "$dir"
if [ ! -f ca.pem ] || [ ! -f ca.key ]; then
  openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 3650 \
    -subj "/CN=windfarm-rl deployment CA" -keyout ca.key -out ca.pem 2>/dev/null
  rm -f learner.pem learner.key
fi
if [ ! -f learner.pem ] || [ ! -f learner.key ]; then
  names="DNS:learner,DNS:localhost,IP:127.0.0.1"
  for name in ${WINDFARM_TLS_NAMES:-}; do names="$names,DNS:$name"; done
  openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -subj "/CN=learner" \
    -keyout learner.key -out learner.csr 2>/dev/null
  openssl x509 -req -in learner.csr -CA ca.pem -CAkey ca.key -CAcreateserial -days 825 \
    -extfile <(printf 'subjectAltName=%s\nextendedKeyUsage=serverAuth\n' "$names") \
    -out learner.pem 2>/dev/null
  rm -f learner.csr ca.srl
fi
if [ ! -f token.env ]; then
  printf 'WINDFARM_TOKEN=%s\n' "$(openssl rand -hex 24)" > token.env
fi
chmod 0755 .
chmod 0644 ca.pem learner.pem learner.key token.env
chmod 0600 ca.key
echo "secrets in $dir: ca.pem, learner.pem, learner.key, token.env"
