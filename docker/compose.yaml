# One broker with its terrain store on a volume, and a scalable pool of
# workers:   docker compose -f docker/compose.yaml up --scale worker=4
name: footfall
services:
  broker:
    build:
      context: ..
      dockerfile: docker/Dockerfile.broker
    image: footfall-broker
    # The dashboard (docs/broker.md) at http://127.0.0.1:8080/ on this host only:
    # it has no authentication, so its port is published to loopback.
    command: ["--bind", "tcp://0.0.0.0:5555", "--data", "/data", "--http", "0.0.0.0:8080"]
    ports:
      - "127.0.0.1:5555:5555"
      - "127.0.0.1:8080:8080"
    volumes:
      - store:/data
    stop_signal: SIGTERM
    stop_grace_period: 30s
    restart: unless-stopped
  worker:
    build:
      context: ..
      dockerfile: docker/Dockerfile.worker
    image: footfall-worker
    command: ["--connect", "tcp://broker:5555", "--cache-mb", "2048"]
    depends_on:
      - broker
    deploy:
      replicas: 2
    stop_signal: SIGTERM
    restart: unless-stopped
volumes:
  store: {}
