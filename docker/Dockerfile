# Facet: build stage with the -dev packages, runtime stage with the shared libraries only.
# Plain Dockerfile syntax (no heredocs, no COPY --link) so older builders (buildah 1.28) take it.
# Build from the repository root, after scripts/install-deps (the page's npm packages):
#   docker build -f docker/Dockerfile -t facet .
FROM debian:bookworm-slim AS build
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      build-essential cmake ninja-build pkg-config \
      libeigen3-dev libdraco-dev libtinygltf-dev nlohmann-json3-dev \
      libcpp-httplib-dev libssl-dev libsqlite3-dev libpq-dev libstb-dev \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY CMakeLists.txt ./
COPY core core
COPY server server
COPY proto proto
RUN cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DFACET_TESTS=OFF \
 && cmake --build build -j"$(nproc)" \
 && strip build/facet

FROM debian:bookworm-slim
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      libdraco7 libtinygltf2d libcpp-httplib0.11 libssl3 libsqlite3-0 libpq5 libgomp1 libstb0 \
 && apt-get clean \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/* /var/cache/debconf/*-old /var/log/apt /var/log/dpkg.log \
 && useradd --system --uid 10001 --home-dir /data --shell /usr/sbin/nologin facet \
 && mkdir -p /data /usr/share/facet \
 && chown facet:facet /data
COPY --from=build /src/build/facet /usr/bin/facet
COPY proto /usr/share/facet/proto
COPY examples /usr/share/facet/examples
# The page and the parts of three.js and lil-gui it imports (web/node_modules from `npm ci`
# in web/, which scripts/install-deps runs; .dockerignore lets only those files in).
COPY web /usr/share/facet/web
RUN test -f /usr/share/facet/web/node_modules/three/build/three.module.js \
 || { echo "web/node_modules is missing: run scripts/install-deps (or npm ci in web/) before building" >&2; exit 1; }
# malloc's heap in transparent huge pages where the host allows them (madvise): a job's first
# touch of its memory faults once per 2 MiB, not per 4 KiB (the README's Memory note).
ENV GLIBC_TUNABLES=glibc.malloc.hugetlb=1
# Every setting of `facet serve` (SPEC §3) as an environment variable; see the README.
ENV FACET_HOST=0.0.0.0 \
    FACET_PORT=8080 \
    FACET_DATA=/data \
    FACET_WORKERS=0 \
    FACET_MAX_UPLOAD_BYTES=536870912 \
    FACET_MAX_FACES=50000000 \
    FACET_MAX_GRID_CELLS=134217728 \
    FACET_MAX_JOB_SECONDS=3600 \
    FACET_MAX_QUEUED_JOBS=1000 \
    FACET_RETENTION_DAYS=0 \
    FACET_SHUTDOWN_GRACE=8 \
    FACET_PROTO_DIR=/usr/share/facet/proto \
    FACET_WEB_DIR=/usr/share/facet/web \
    FACET_CORS_ORIGIN= \
    FACET_API_KEYS= \
    FACET_STORE=sqlite \
    FACET_DATABASE_URL= \
    FACET_ARTIFACT_DIR= \
    FACET_REPLICA_ID= \
    FACET_LEASE_SECONDS=30
USER facet
VOLUME ["/data"]
EXPOSE 8080
# bash's /dev/tcp: no curl needed in the image.
HEALTHCHECK --interval=10s --timeout=3s --start-period=5s --retries=3 \
  CMD ["bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/${FACET_PORT:-8080} && printf 'GET /healthz HTTP/1.0\\r\\n\\r\\n' >&3 && grep -q '\"status\":\"ok\"' <&3"]
# facet takes SIGTERM itself (also as PID 1): running jobs get FACET_SHUTDOWN_GRACE seconds,
# the rest run again at the next start.
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/bin/facet", "serve"]
