# ReLoc fleet demo: one localization server, one trainer service, three simulated robots replaying
# different synthetic traversals over DDS. From the repository root:
#   docker compose -f docker/compose.yaml up --build
# Networks without multicast: add the Fast DDS discovery server and point every participant at it:
#   RELOC_DDS_PROFILES_FILE=/opt/reloc/share/reloc_discovery_profiles.xml \
#     docker compose -f docker/compose.yaml --profile discovery up
# Env (host shell or docker/.env): RELOC_DOMAIN (DDS domain id, default 0), RELOC_DDS_PROFILE (udp),
# RELOC_DDS_PROFILES_FILE, RELOC_TRAIN_PROFILE (tiny | cpu), RELOC_LOG_LEVEL, RELOC_PKI_DAYS (365).
#
# DDS Security is on: the one-shot `pki` service makes the fleet's PKI (scripts/make-pki) and
# every DDS participant mounts only its own bundle (its key, its certificate, the two CA
# certificates, its signed permissions, the signed governance, the CRL) at /run/reloc/pki; the CA
# keys stay in the pki-ca volume, which only `pki` mounts. Revoke a robot with
#   docker compose -f docker/compose.yaml run --rm pki /opt/reloc/bin/make-pki --out /pki --revoke robot-2
# and restart the server. Opting out (a lab network, the discovery profile below) is explicit,
# and every participant logs that security is off:  RELOC_SECURITY_DIR= docker compose ... up
# The discovery server (`fastdds discovery`) takes no DDS Security settings in Fast DDS 2.9, so the
# discovery profile needs that opt-out.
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
  RELOC_SECURITY_DIR: ${RELOC_SECURITY_DIR-/run/reloc/pki}  # set to empty: security off

x-client-image: &client-image
  image: reloc-client:latest
  build: {context: .., dockerfile: docker/Dockerfile, target: client}

# One simulated robot; every robot replays its own traversal under its own robot id.
x-robot: &robot
  <<: *client-image
  environment: *dds-env
  networks: [reloc]
  depends_on:
    pki: {condition: service_completed_successfully}
    sim: {condition: service_completed_successfully}
    server: {condition: service_healthy}
  restart: "no"

services:
  # One-shot: the fleet's DDS Security PKI, one bundle per participant in its own volume (kept
  # when present: re-running adds nothing and refreshes the CRL). Root only to hand each bundle
  # to the images' user (uid 10001); no network.
  pki:
    <<: *client-image
    user: root
    network_mode: none
    entrypoint: ["/bin/sh", "-ec"]
    command:
      - |
        /opt/reloc/bin/make-pki --out /pki --robots robot-1,robot-2,robot-3 --servers server-1 \
          --trainers trainer --operators monitor --days ${RELOC_PKI_DAYS:-365}
        for b in robot-1 robot-2 robot-3 server-1 trainer monitor; do chown -R 10001 /pki/$$b; done
    volumes: ["pki-ca:/pki/ca", "pki-server-1:/pki/server-1", "pki-trainer:/pki/trainer", "pki-monitor:/pki/monitor",
              "pki-robot-1:/pki/robot-1", "pki-robot-2:/pki/robot-2", "pki-robot-3:/pki/robot-3"]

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
      # The health check reads the status topic as an operator identity of its own.
      RELOC_HEALTH_SECURITY_DIR: ${RELOC_SECURITY_DIR-/run/reloc/monitor}
    volumes: ["models:/models:ro", "pki-server-1:/run/reloc/pki:ro", "pki-monitor:/run/reloc/monitor:ro"]
    networks: [reloc]
    healthcheck:
      test: ["CMD", "/opt/reloc/bin/healthcheck"]
      interval: 10s
      timeout: 8s
      start_period: 60s
      retries: 3
    depends_on:
      pki: {condition: service_completed_successfully}
      train: {condition: service_completed_successfully}
    restart: unless-stopped

  # Trains new scenes on request (reloc_trainer submit ...) and announces each new bundle with a
  # model-ready event; the server loads it without a restart.
  trainer:
    image: reloc-trainer:latest
    build: {context: .., dockerfile: docker/Dockerfile, target: trainer}
    command: ["serve", "--data-root", "/data", "--model-root", "/models", "--domain", "${RELOC_DOMAIN:-0}"]
    environment: *dds-env
    volumes: ["data:/data:ro", "models:/models", "pki-trainer:/run/reloc/pki:ro"]
    networks: [reloc]
    depends_on:
      pki: {condition: service_completed_successfully}
      train: {condition: service_completed_successfully}
    restart: unless-stopped

  robot-1:
    <<: *robot
    volumes: ["data:/data", "pki-robot-1:/run/reloc/pki:ro"]
    command: ["replay", "/data/town", "--sequence", "test_00", "--scene", "town", "--robot-id", "robot-1",
              "--rate", "10", "--wait-server", "120", "--no-progress", "--domain", "${RELOC_DOMAIN:-0}",
              "--out", "/data/results/robot-1.csv"]
  robot-2:
    <<: *robot
    volumes: ["data:/data", "pki-robot-2:/run/reloc/pki:ro"]
    command: ["replay", "/data/town", "--sequence", "test_01", "--scene", "town", "--robot-id", "robot-2",
              "--rate", "10", "--wait-server", "120", "--no-progress", "--domain", "${RELOC_DOMAIN:-0}",
              "--out", "/data/results/robot-2.csv"]
  robot-3:
    <<: *robot
    volumes: ["data:/data", "pki-robot-3:/run/reloc/pki:ro"]
    command: ["replay", "/data/town", "--sequence", "test_02", "--scene", "town", "--robot-id", "robot-3",
              "--rate", "10", "--wait-server", "120", "--no-progress", "--domain", "${RELOC_DOMAIN:-0}",
              "--out", "/data/results/robot-3.csv"]

  # Optional (--profile discovery): a Fast DDS discovery server for networks without multicast, at
  # a fixed address because Fast DDS locators take IPv4 addresses, not service names.
  discovery:
    <<: *client-image
    profiles: [discovery]
    # Bound to its own address on the fleet network, not every interface; published on the host
    # address RELOC_DISCOVERY_BIND (default loopback only) for participants on other hosts.
    entrypoint: ["fastdds", "discovery", "-i", "0", "-l", "172.28.0.2", "-p", "11811"]
    networks:
      reloc: {ipv4_address: 172.28.0.2}
    ports: ["${RELOC_DISCOVERY_BIND:-127.0.0.1}:11811:11811/udp"]
    restart: unless-stopped

volumes:
  data: {}
  models: {}
  pki-ca: {}
  pki-server-1: {}
  pki-trainer: {}
  pki-monitor: {}
  pki-robot-1: {}
  pki-robot-2: {}
  pki-robot-3: {}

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
