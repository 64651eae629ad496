#!/usr/bin/env bash
# Makes the certificates of a run across hosts (docs/SCALING.md): one CA, and a certificate
# and key per host name, each signed by the CA, for Zenoh's TLS with mutual authentication.
# Copy DIR/ca.pem, DIR/NAME.pem and DIR/NAME.key to host NAME; keep DIR/ca.key off the hosts.
# An existing DIR/ca.pem is kept, so hosts can be added later. Needs openssl.
set -euo pipefail
usage="usage: scripts/study/make_certs.sh DIR NAME [NAME ...]   (the launcher's name is \"launcher\"; e.g. certs launcher a b)"
case ${1:-} in -h | --help) echo "$usage"; exit 0 ;; esac
if [ $# -lt 2 ]; then
  echo "$usage" >&2
  exit 2
fi
dir=$1
shift
mkdir -p "$dir"
if [ ! -f "$dir/ca.pem" ]; then
  openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 825 \
    -subj "/CN=urban-swarm run CA" -keyout "$dir/ca.key" -out "$dir/ca.pem" 2>/dev/null
fi
for name in "$@"; do
  case "$name" in
    *[!A-Za-z0-9-]* | "") echo "$0: '$name': a host name is letters, digits or '-'" >&2; exit 2 ;;
  esac
  openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes \
    -subj "/CN=$name" -keyout "$dir/$name.key" -out "$dir/$name.csr" 2>/dev/null
  # rustls wants a DNS name in the certificate; the hosts do not check it (they check the CA).
  printf 'subjectAltName=DNS:%s,DNS:localhost,IP:127.0.0.1\nextendedKeyUsage=serverAuth,clientAuth\n' "$name" > "$dir/$name.ext"
  openssl x509 -req -in "$dir/$name.csr" -CA "$dir/ca.pem" -CAkey "$dir/ca.key" -CAcreateserial \
    -days 825 -extfile "$dir/$name.ext" -out "$dir/$name.pem" 2>/dev/null
  rm -f "$dir/$name.csr" "$dir/$name.ext"
  chmod 600 "$dir/$name.key"
  echo "$dir/$name.pem, $dir/$name.key"
done
