# The login of the second physics shard, for the secure deployment with shards:
#
#   docker compose -f deploy/docker-compose.yml -f deploy/docker-compose.shards.yml \
#       -f deploy/docker-compose.secure.yml -f deploy/docker-compose.secure-shards.yml up
#
# (docker-compose.secure.yml covers the services of docker-compose.yml; physics-1 exists only
# with docker-compose.shards.yml, so its login is set here.)

services:
  physics-1:
    environment:
      WAKEFIELD_ZENOH_CONFIG: /etc/wakefield/zenoh/client.json5
      WAKEFIELD_ZENOH_USER: physics
      WAKEFIELD_ZENOH_PASSWORD_FILE: /run/secrets/physics_password
    secrets: [physics_password]
