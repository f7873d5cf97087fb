#!/usr/bin/env bash
# Make the secrets of a secure deployment, for trying it (deploy/docker-compose.secure.yml and
# deploy/docker-compose.tls.yml read them from deploy/secrets/; docs/deploy.md, "Access control"):
#
#   <role>.password   one random password per login: physics water wind waves mavlink rerun
#                     ros2 operator viewer shard-host (each service gets its own file, nothing else)
#   logins.txt        user:password lines, the router's login dictionary (the router's alone)
#   ca.pem, ca.key    a self-signed certificate authority (10 days) ...
#   router.pem/.key   ... and the router's certificate it signs: DNS router, localhost, 127.0.0.1
#
#   bash deploy/make_secrets.sh [DIR]        (default deploy/secrets; refuses to overwrite)
#
# A self-signed CA is for trying TLS, not for production: use your own PKI there.  DIR is kept out
# of version control (.gitignore) and out of the image (deploy/Dockerfile.dockerignore).
set -euo pipefail
umask 077

dir=${1:-"$(cd "$(dirname "$0")" && pwd)/secrets"}
roles="physics water wind waves mavlink rerun ros2 operator viewer shard-host"
days=${WAKEFIELD_CA_DAYS:-10}

if ! command -v openssl >/dev/null 2>&1; then
    echo "make_secrets.sh: openssl is needed (apt-get install openssl)" >&2
    exit 2
fi
if [ -e "$dir/logins.txt" ] || [ -e "$dir/ca.pem" ]; then
    echo "make_secrets.sh: $dir holds secrets already; remove them first to make new ones" >&2
    exit 2
fi
mkdir -p "$dir"
chmod 700 "$dir"

: >"$dir/logins.txt"
for role in $roles; do
    pw=$(openssl rand -hex 24)
    printf '%s\n' "$pw" >"$dir/$role.password"
    printf '%s:%s\n' "$role" "$pw" >>"$dir/logins.txt"
done

openssl req -x509 -newkey rsa:2048 -nodes -days "$days" -subj "/CN=wakefield test CA" \
    -keyout "$dir/ca.key" -out "$dir/ca.pem" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign" \
    2>/dev/null
openssl req -newkey rsa:2048 -nodes -subj "/CN=router" \
    -keyout "$dir/router.key" -out "$dir/router.csr" 2>/dev/null
ext="$dir/router.ext"
printf '%s\n' "subjectAltName=DNS:router,DNS:localhost,IP:127.0.0.1" \
    "extendedKeyUsage=serverAuth" >"$ext"
openssl x509 -req -in "$dir/router.csr" -CA "$dir/ca.pem" -CAkey "$dir/ca.key" \
    -CAcreateserial -days "$days" -out "$dir/router.pem" -extfile "$ext" 2>/dev/null
rm -f "$dir/router.csr" "$ext" "$dir/ca.srl"
chmod 644 "$dir/ca.pem"  # the CA certificate is public; every key and password stays 0600
echo "make_secrets.sh: wrote $(ls "$dir" | tr '\n' ' ')into $dir"
