# ReLoc fleet demo: one localization server, one trainer service, three simulated robots replaying
# different synthetic traversals over DDS. From the repository root:
#   docker compose -f docker/compose.yaml up --build
# Networks without multicast: add the Fast DDS discovery server and point every participant at it:
#   RELOC_DDS_PROFILES_FILE=/opt/reloc/share/reloc_discovery_profiles.xml \
#     docker compose -f docker/compose.yaml --profile discovery up
# Env (host shell or docker/.env): RELOC_DOMAIN (DDS domain id, default 0), RELOC_DDS_PROFILE (udp),
# RELOC_DDS_PROFILES_FILE, RELOC_TRAIN_PROFILE (tiny | cpu), RELOC_LOG_LEVEL.
#
# Transport: UDP-only by default. Each container has its own IPC namespace, so Fast DDS shared
# memory cannot reach another container; the "udp" profile (4 MiB socket buffers) carries 400 KB
# scans at ~0.7 ms round trip on one host. SHM (~0.6 ms, less CPU for large scans) needs every
# DDS container to share the host's IPC and network namespaces; see the commented block at the end.

x-dds-env: &dds-env
  RELOC_DOMAIN: ${RELOC_DOMAIN:-0}
  RELOC_DDS_PROFILE: ${RELOC_DDS_PROFILE:-udp}
  RELOC_DDS_PROFILES_FILE: ${RELOC_DDS_PROFILES_FILE:-/opt/reloc/share/reloc_profiles.xml}
  RELOC_LOG_LEVEL: ${RELOC_LOG_LEVEL:-info}

x-client-image: &client-image
  image: reloc-client:latest
  build: {context: .., dockerfile: docker/Dockerfile, target: client}

# One simulated robot; every robot replays its own traversal under its own robot id.
x-robot: &robot
  <<: *client-image
  environment: *dds-env
  volumes: ["data:/data"]
  networks: [reloc]
  depends_on:
    sim: {condition: service_completed_successfully}
    server: {condition: service_healthy}
  restart: "no"

services:
  # One-shot: the synthetic town (2 training + 3 test traversals) and a pre-training town for the
  # scene-agnostic backbone, into the data volume. Skipped when already there.
  sim:
    <<: *client-image
    entrypoint: ["/bin/sh", "-ec"]
    command:
      - |
        [ -f /data/town/dataset.json ] || /opt/reloc/bin/reloc_sim generate --preset demo --seed 1 --train 2 --test 3 --out /data/town
        [ -f /data/pretrain/dataset.json ] || /opt/reloc/bin/reloc_sim generate --preset demo --seed 101 --test 0 --out /data/pretrain
    volumes: ["data:/data"]
    networks: [reloc]

  # One-shot: train the backbone (stage 0, on the pre-training town) and the town model (stages
  # 1+2), then lay the bundles out as the server expects: /models/backbone.safetensors and
  # /models/scenes/<scene>.safetensors. Skipped when the scene bundle exists.
  train:
    image: reloc-trainer:latest
    build: {context: .., dockerfile: docker/Dockerfile, target: trainer}
    entrypoint: ["/bin/sh", "-ec"]
    command:
      - |
        [ -f /models/scenes/town.safetensors ] && exit 0
        /opt/reloc/bin/reloc_trainer run --stage all --profile ${RELOC_TRAIN_PROFILE:-tiny} --no-progress \
          --backbone-dataset /data/pretrain --dataset /data/town --scene town --out /models/train
        mkdir -p /models/scenes
        cp /models/train/backbone.safetensors /models/backbone.safetensors
        cp /models/train/town.safetensors /models/scenes/town.safetensors
    environment: *dds-env
    volumes: ["data:/data:ro", "models:/models"]
    networks: [reloc]
    depends_on:
      sim: {condition: service_completed_successfully}

  server:
    image: reloc-server:latest
    build: {context: .., dockerfile: docker/Dockerfile, target: server}
    command: ["--backbone", "/models/backbone.safetensors", "--scenes", "/models/scenes", "--model-root", "/models",
              "--server-id", "server-1", "--domain", "${RELOC_DOMAIN:-0}"]
    environment:
      <<: *dds-env
      RELOC_SERVER_ID: server-1  # scripts/healthcheck looks for this server's heartbeat
    volumes: ["models:/models:ro"]
    networks: [reloc]
    healthcheck:
      test: ["CMD", "/opt/reloc/bin/healthcheck"]
      interval: 10s
      timeout: 8s
      start_period: 60s
      retries: 3
    depends_on:
      train: {condition: service_completed_successfully}
    restart: unless-stopped

  # Trains new scenes on request (reloc_trainer submit ...) and announces each new bundle with a
  # model-ready event; the server loads it without a restart.
  trainer:
    image: reloc-trainer:latest
    build: {context: .., dockerfile: docker/Dockerfile, target: trainer}
    command: ["serve", "--data-root", "/data", "--model-root", "/models", "--domain", "${RELOC_DOMAIN:-0}"]
    environment: *dds-env
    volumes: ["data:/data:ro", "models:/models"]
    networks: [reloc]
    depends_on:
      train: {condition: service_completed_successfully}
    restart: unless-stopped

  robot-1:
    <<: *robot
    command: ["replay", "/data/town", "--sequence", "test_00", "--scene", "town", "--robot-id", "robot-1",
              "--rate", "10", "--wait-server", "120", "--no-progress", "--domain", "${RELOC_DOMAIN:-0}",
              "--out", "/data/results/robot-1.csv"]
  robot-2:
    <<: *robot
    command: ["replay", "/data/town", "--sequence", "test_01", "--scene", "town", "--robot-id", "robot-2",
              "--rate", "10", "--wait-server", "120", "--no-progress", "--domain", "${RELOC_DOMAIN:-0}",
              "--out", "/data/results/robot-2.csv"]
  robot-3:
    <<: *robot
    command: ["replay", "/data/town", "--sequence", "test_02", "--scene", "town", "--robot-id", "robot-3",
              "--rate", "10", "--wait-server", "120", "--no-progress", "--domain", "${RELOC_DOMAIN:-0}",
              "--out", "/data/results/robot-3.csv"]

  # Optional (--profile discovery): a Fast DDS discovery server for networks without multicast, at
  # a fixed address because Fast DDS locators take IPv4 addresses, not service names.
  discovery:
    <<: *client-image
    profiles: [discovery]
    entrypoint: ["fastdds", "discovery", "-i", "0", "-l", "0.0.0.0", "-p", "11811"]
    networks:
      reloc: {ipv4_address: 172.28.0.2}
    ports: ["11811:11811/udp"]  # so participants on other hosts can reach it
    restart: unless-stopped

volumes:
  data: {}
  models: {}

networks:
  reloc:
    ipam:
      config: [{subnet: 172.28.0.0/24}]

# SHM alternative (one host only): shared memory needs a common /dev/shm and the host network, so
# every DDS service (server, trainer, robots) gets
#     ipc: host
#     network_mode: host        # replaces `networks:`; the fixed-address discovery server goes
#                               # away (use 127.0.0.1:11811 in the discovery profiles file instead)
#     environment: {RELOC_DDS_PROFILE: shm}
# Trade-off: SHM saves the UDP copies and socket-buffer tuning for 0.3-2 MB scans and is the fastest
# path on one machine, but the containers share the host's IPC and network namespaces (no isolation,
# port clashes with other DDS users on the host, RTPS ports 7400+250*domain open on the host
# interfaces); UDP keeps containers isolated and also works across hosts.
