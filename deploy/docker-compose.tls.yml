# The secure deployment over TLS: on top of docker-compose.secure.yml, the router listens on a
# tls/ endpoint with the certificate of deploy/make_secrets.sh's test CA (deploy/zenoh/acl-tls.json5,
# the same logins and rules) and every service checks it against that CA.
#
#   bash deploy/make_secrets.sh
#   docker compose -f deploy/docker-compose.yml -f deploy/docker-compose.secure.yml \
#       -f deploy/docker-compose.tls.yml up
#
# Other clients connect to tls/HOST:7447 with WAKEFIELD_ZENOH_TLS_CA=deploy/secrets/ca.pem and
# their own login (docs/deploy.md).  A self-signed CA is for trying; use your own PKI otherwise.

x-tls: &tls
  WAKEFIELD_ZENOH_CONNECT: ${WAKEFIELD_ROUTER_TLS:-tls/router:7447}
  WAKEFIELD_ZENOH_TLS_CA: /run/secrets/zenoh_ca

services:
  router:
    command: ["-c", "/etc/zenoh/acl-tls.json5", "--rest-http-port", "127.0.0.1:8000"]
    secrets: [zenoh_logins, zenoh_router_cert, zenoh_router_key]
  water:
    environment: *tls
    secrets: [zenoh_ca]
  wind:
    environment: *tls
    secrets: [zenoh_ca]
  waves:
    environment: *tls
    secrets: [zenoh_ca]
  physics:
    environment: *tls
    secrets: [zenoh_ca]
  mavlink:
    environment: *tls
    secrets: [zenoh_ca]
  rerun:
    environment: *tls
    secrets: [zenoh_ca]

secrets:
  zenoh_ca:
    file: ./secrets/ca.pem
  zenoh_router_cert:
    file: ./secrets/router.pem
  zenoh_router_key:
    file: ./secrets/router.key
