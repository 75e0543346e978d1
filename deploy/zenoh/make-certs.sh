#!/usr/bin/env bash
# Certificates for Zenoh with mutual TLS: a private CA, the router's certificate (for the names
# the services reach it by) and one client certificate per service, its common name the
# service's name — the subject the router's access-control list matches.
#   deploy/zenoh/make-certs.sh [OUT_DIR] [ROUTER_NAMES]
# OUT_DIR defaults to deploy/zenoh/certs; ROUTER_NAMES (comma-separated DNS names) to zenoh,localhost.
# Keep OUT_DIR secret: ca-key.pem signs new members of the bus.
set -euo pipefail
out=${1:-deploy/zenoh/certs}
names=${2:-zenoh,localhost}
clients=(mapper detector lifter planner navigator gateway ros2bridge splatter player)
days=825
mkdir -p "$out"
cd "$out"
umask 077

if [[ ! -f ca.pem ]]; then
  openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -days "$days" \
    -subj "/CN=LiftNav bus CA" -keyout ca-key.pem -out ca.pem 2>/dev/null
fi

sign() {  # name, subjectAltName
  local name=$1 san=$2
  openssl req -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -subj "/CN=$name" \
    -keyout "$name-key.pem" -out "$name.csr" 2>/dev/null
  printf 'subjectAltName=%s\nextendedKeyUsage=serverAuth,clientAuth\n' "$san" > "$name.ext"
  openssl x509 -req -in "$name.csr" -CA ca.pem -CAkey ca-key.pem -CAcreateserial -days "$days" \
    -extfile "$name.ext" -out "$name.pem" 2>/dev/null
  rm -f "$name.csr" "$name.ext"
}

router_san=$(echo "$names" | tr ',' '\n' | sed 's/^/DNS:/' | paste -sd, -),IP:127.0.0.1
sign router "$router_san"
for client in "${clients[@]}"; do
  sign "$client" "DNS:$client"
done
chmod 0644 ca.pem router.pem "${clients[@]/%/.pem}"
chmod 0600 ./*-key.pem
if [[ $(id -u) == 0 ]]; then  # the services' containers run as uid 10001 (docker/install.sh)
  chown 10001:10001 "${clients[@]/%/-key.pem}"
else
  echo "note: the services run as uid 10001; make their keys readable to it: sudo chown 10001 $out/{$(IFS=,; echo "${clients[*]}")}-key.pem"
fi
echo "wrote the CA, router and ${#clients[@]} service certificates to $out"
