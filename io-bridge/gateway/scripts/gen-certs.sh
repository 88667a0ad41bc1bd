#!/usr/bin/env bash
# Throwaway certificates for the gateway's mutual TLS (docs/deployment.md): a CA, one
# server certificate for the solver PC (its address in the subjectAltName, which the remote
# gateways verify), and one client certificate per remote PC (its name as the common name,
# which the solver PC's access control can name). For tests and first set-ups only: a real
# cabin keeps its CA key off the PCs.
#
#   gen-certs.sh OUT_DIR SERVER_ADDRESS [CLIENT_NAME...]
#   gen-certs.sh config/certs 10.10.0.1 visual-pc motion-pc
set -euo pipefail
out=${1:?usage: gen-certs.sh OUT_DIR SERVER_ADDRESS [CLIENT_NAME...]}
addr=${2:?usage: gen-certs.sh OUT_DIR SERVER_ADDRESS [CLIENT_NAME...]}
shift 2
clients=("$@")
[ ${#clients[@]} -gt 0 ] || clients=(visual-pc motion-pc)
command -v openssl >/dev/null || { echo "gen-certs.sh: openssl not found" >&2; exit 1; }
mkdir -p "$out"
cd "$out"
umask 077
days=30
openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes \
  -keyout ca.key -out ca.pem -days "$days" -subj "/CN=sim-cabin-ca" \
  -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign" \
  2>/dev/null
if [[ $addr =~ ^[0-9.]+$ || $addr == *:* ]]; then san="IP:$addr"; else san="DNS:$addr"; fi
sign() { # name san extendedKeyUsage
  openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes \
    -keyout "$1.key" -out "$1.csr" -subj "/CN=$1" 2>/dev/null
  printf 'subjectAltName=%s\nextendedKeyUsage=%s\nbasicConstraints=CA:FALSE\n' "$2" "$3" > "$1.ext"
  openssl x509 -req -in "$1.csr" -CA ca.pem -CAkey ca.key -CAcreateserial \
    -out "$1.pem" -days "$days" -extfile "$1.ext" 2>/dev/null
  rm -f "$1.csr" "$1.ext"
}
sign solver-pc "$san,DNS:solver-pc" serverAuth,clientAuth
for c in "${clients[@]}"; do sign "$c" "DNS:$c" clientAuth,serverAuth; done
rm -f ca.srl
chmod 0600 ./*.key
echo "gen-certs.sh: CA, solver-pc ($san) and ${clients[*]} in $(pwd)"
