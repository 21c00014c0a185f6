# syntax=docker/dockerfile:1
# Multi-stage images for the three services. Build:  docker build -f docker/Dockerfile --target server -t reloc-server .
# The build stage runs exactly what CI runs: scripts/install-deps, then scripts/build.
ARG DEBIAN=debian:12

FROM ${DEBIAN} AS build
WORKDIR /src
COPY scripts/install-deps scripts/install-deps
RUN scripts/install-deps --all && rm -rf /var/lib/apt/lists/*
COPY . .
RUN RELOC_JOBS=$(nproc) scripts/build -DRELOC_BUILD_TESTS=OFF -DRELOC_BUILD_BENCHMARKS=OFF \
 && mkdir -p /out/bin /out/share \
 && cp build/server/reloc_server build/client/reloc_client build/trainer/reloc_trainer \
       build/tools/sim/reloc_sim build/tools/model/reloc_model /out/bin/ \
 && cp dds/profiles/reloc_profiles.xml docker/reloc_discovery_profiles.xml /out/share/ \
 && cp -r dds/security /out/share/security \
 && cp scripts/install-deps scripts/healthcheck scripts/make-pki /out/bin/

# Shared runtime base: non-root user, volumes for models and datasets, DDS profile from the env.
FROM ${DEBIAN} AS runtime-base
ENV RELOC_DDS_PROFILES_FILE=/opt/reloc/share/reloc_profiles.xml \
    RELOC_DDS_PROFILE=udp \
    RELOC_DOMAIN=0 \
    RELOC_LOG_LEVEL=info \
    OMP_WAIT_POLICY=PASSIVE
# /run/reloc/pki: where compose mounts a participant's DDS Security bundle (docker/compose.yaml).
RUN useradd --create-home --uid 10001 reloc && mkdir -p /models /data /run/reloc/pki \
 && chown reloc /models /data /run/reloc/pki
VOLUME ["/models", "/data"]

FROM runtime-base AS client
COPY --from=build /out/bin/install-deps /opt/reloc/bin/install-deps
RUN /opt/reloc/bin/install-deps --runtime-client && rm -rf /var/lib/apt/lists/*
COPY --from=build /out/bin/reloc_client /out/bin/reloc_sim /out/bin/make-pki /opt/reloc/bin/
COPY --from=build /out/share /opt/reloc/share
USER reloc
ENTRYPOINT ["/opt/reloc/bin/reloc_client"]

FROM runtime-base AS server
COPY --from=build /out/bin/install-deps /opt/reloc/bin/install-deps
RUN /opt/reloc/bin/install-deps --runtime-server && rm -rf /var/lib/apt/lists/*
COPY --from=build /out/bin/reloc_server /out/bin/reloc_model /out/bin/reloc_client /out/bin/healthcheck /opt/reloc/bin/
COPY --from=build /out/share /opt/reloc/share
USER reloc
# Healthy while this server's own status heartbeat is seen on the domain.
HEALTHCHECK --interval=10s --timeout=8s --start-period=30s --retries=3 CMD ["/opt/reloc/bin/healthcheck"]
ENTRYPOINT ["/opt/reloc/bin/reloc_server"]
CMD ["--backbone", "/models/backbone.safetensors", "--scenes", "/models/scenes"]

FROM runtime-base AS trainer
COPY --from=build /out/bin/install-deps /opt/reloc/bin/install-deps
RUN /opt/reloc/bin/install-deps --runtime-server && rm -rf /var/lib/apt/lists/*
COPY --from=build /out/bin/reloc_trainer /out/bin/reloc_sim /opt/reloc/bin/
COPY --from=build /out/share /opt/reloc/share
USER reloc
ENTRYPOINT ["/opt/reloc/bin/reloc_trainer"]
CMD ["serve", "--data-root", "/data", "--model-root", "/models"]
