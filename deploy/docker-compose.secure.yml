# A shared deployment: the router requires a login and applies access control
# (deploy/zenoh/acl.json5); each service logs in with a role of its own.  Only the physics may
# subscribe to actuator commands; only "operator" clients and the MAVLink gateway may publish
# them; "viewer" clients are read-only; clients without a login are refused.
#
#   bash deploy/make_secrets.sh          # once: deploy/secrets/ (passwords, a test CA)
#   docker compose -f deploy/docker-compose.yml -f deploy/docker-compose.secure.yml up
#
# Secrets are compose secrets: each container gets only its own password file, mounted in
# /run/secrets (never in the image, never in an environment variable); the router alone gets the
# login dictionary.  The services run as uid 1000: the password files must be readable by it
# (chown 1000 deploy/secrets/*.password, or set WAKEFIELD_UID to your own id).

x-login: &login
  WAKEFIELD_ZENOH_CONFIG: /etc/wakefield/zenoh/client.json5

services:
  router:
    command: ["-c", "/etc/zenoh/acl.json5", "--rest-http-port", "127.0.0.1:8000"]
    secrets: [zenoh_logins]
  water:
    environment:
      <<: *login
      WAKEFIELD_ZENOH_USER: water
      WAKEFIELD_ZENOH_PASSWORD_FILE: /run/secrets/water_password
    secrets: [water_password]
  wind:
    environment:
      <<: *login
      WAKEFIELD_ZENOH_USER: wind
      WAKEFIELD_ZENOH_PASSWORD_FILE: /run/secrets/wind_password
    secrets: [wind_password]
  waves:
    environment:
      <<: *login
      WAKEFIELD_ZENOH_USER: waves
      WAKEFIELD_ZENOH_PASSWORD_FILE: /run/secrets/waves_password
    secrets: [waves_password]
  physics:
    environment:
      <<: *login
      WAKEFIELD_ZENOH_USER: physics
      WAKEFIELD_ZENOH_PASSWORD_FILE: /run/secrets/physics_password
    secrets: [physics_password]
  mavlink:
    environment:
      <<: *login
      WAKEFIELD_ZENOH_USER: mavlink
      WAKEFIELD_ZENOH_PASSWORD_FILE: /run/secrets/mavlink_password
    secrets: [mavlink_password]
  rerun:
    environment:
      <<: *login
      WAKEFIELD_ZENOH_USER: rerun
      WAKEFIELD_ZENOH_PASSWORD_FILE: /run/secrets/rerun_password
    secrets: [rerun_password]

secrets:
  zenoh_logins:
    file: ./secrets/logins.txt
  water_password:
    file: ./secrets/water.password
  wind_password:
    file: ./secrets/wind.password
  waves_password:
    file: ./secrets/waves.password
  physics_password:
    file: ./secrets/physics.password
  mavlink_password:
    file: ./secrets/mavlink.password
  rerun_password:
    file: ./secrets/rerun.password
