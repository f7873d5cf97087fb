# A shared deployment: the router requires a login and applies access control
# (deploy/zenoh/acl.json5), and each service logs in with its own user (deploy/zenoh/secure/).
# Only the physics may subscribe to actuator commands; only "operator" clients and the MAVLink
# gateway may publish them; "viewer" clients are read-only; clients without a login are refused.
#
#   docker compose -f deploy/docker-compose.yml -f deploy/docker-compose.secure.yml up
#
# Replace the example passwords in zenoh/acl.json5, zenoh/secure/credentials.txt and
# zenoh/secure/*.json5 first (docs/deploy.md, "Access control").

services:
  router:
    command: ["-c", "/etc/zenoh/acl.json5", "--rest-http-port", "127.0.0.1:8000"]
  water:
    environment:
      WAKEFIELD_ZENOH_CONFIG: /etc/wakefield/zenoh/secure/fields.json5
  wind:
    environment:
      WAKEFIELD_ZENOH_CONFIG: /etc/wakefield/zenoh/secure/fields.json5
  waves:
    environment:
      WAKEFIELD_ZENOH_CONFIG: /etc/wakefield/zenoh/secure/fields.json5
  physics:
    environment:
      WAKEFIELD_ZENOH_CONFIG: /etc/wakefield/zenoh/secure/physics.json5
  mavlink:
    environment:
      WAKEFIELD_ZENOH_CONFIG: /etc/wakefield/zenoh/secure/mavlink.json5
  rerun:
    environment:
      WAKEFIELD_ZENOH_CONFIG: /etc/wakefield/zenoh/secure/rerun.json5
