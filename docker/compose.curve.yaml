# CURVE for the farm: traffic encrypted, and only the keys in keys/allowed get
# in (docs/security.md). Layered over compose.yaml:
#
#   mkdir -p docker/keys/allowed
#   footfall keygen docker/keys/broker
#   footfall keygen docker/keys/worker          # one key for the whole worker pool
#   cp docker/keys/worker docker/keys/allowed/  # and each artist's public certificate
#   chown -R 10001 docker/keys                  # the images' footfall user
#   docker compose -f docker/compose.yaml -f docker/compose.curve.yaml up --scale worker=4
#
# Clients then say --curve --cert THEIR_secret --server-key docker/keys/broker.
# The broker re-reads keys/allowed when it changes: no restart to add an artist.
services:
  broker:
    command: ["--bind", "tcp://0.0.0.0:5555", "--data", "/data",
              "--curve", "--cert", "/keys/broker_secret", "--allow", "/keys/allowed"]
    volumes:
      - store:/data
      - ./keys:/keys:ro
  worker:
    command: ["--connect", "tcp://broker:5555", "--cache-mb", "2048",
              "--curve", "--cert", "/keys/worker_secret", "--server-key", "/keys/broker"]
    volumes:
      - ./keys:/keys:ro
